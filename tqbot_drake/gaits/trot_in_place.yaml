# Trot in place ("spot trot"): μ = π/2 turns the hip trajectory into stepping on the spot.
# Thesis Tables 4.1, 4.2; its frequency is not tabulated: trot's 1 Hz (assumed).
name: trot_in_place
source: thesis Tables 4.1, 4.2; frequency assumed (trot's); knee swing changed (below)
frequency: {stance: 1.0, swing: 1.0}
amplitude:
  stance: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.0, hip: 0.0, knee: 0.0}
  swing: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.0, hip: 0.15, knee: 0.4}
# knee swing 0.4 rad (the trot's knee lift), not the thesis's 0.5: at 0.5 the robot creeps back
# and to the side and turns, 0.35 m from its start after 20 s (yaw +49°); at 0.4 it stays within
# 0.23 m over 20 s (0.29 m over 40 s; yaw −2° at 20 s). Measured on the default robot (cable
# spine, configuration 2); with hip swing 0 to 0.15 and knee 0.35 to 0.45 it ends 0.10 to
# 0.22 m from its start after 20 s, while knee 0.6 or knee lags shifted by ±π/8 fall or drift 0.4 to 0.75 m.
phase_lags_pi: [0, 0, 0,  0, 0, 0, 0,  1, 0, 0, 1,  0, 1, 1, 0]
stance_phase_offset_pi: 0.5
