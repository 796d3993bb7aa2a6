# Pace: lateral legs in phase. Thesis Tables 4.1–4.3, 5.1.
# Adapted to our model (measured): as printed the pace tips over sideways within 1.2 s whatever
# the knee timing, frequency or hip reversal (the support line of one side's two feet lies only
# 0.15 m from the body's centre line under a centre of mass 0.4 m up). With the shoulders
# abducted by 0.15 rad (a wider stance), it stays up; the knees' lags shifted by π and a 0.3 rad
# knee lift then make it pace forward 4.36 m in 20 s (as printed: 1.49 m backward in 8 s; with
# a 3π/2 shift the trunk touches the ground after 3 m).
name: pace
source: thesis Tables 4.1, 4.2, 4.3, 5.1; shoulder offset, knee lags and lift adapted (measured)
frequency: {stance: 1.3, swing: 1.3}
amplitude:
  stance: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.0, hip: 0.175, knee: 0.0}
  swing: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.025, hip: 0.175, knee: 0.3}
offset:
  hip: -0.087
  shoulder: 0.15
phase_lags_pi: [0, 0, 0,  1.5, 1.5, 0.5, 0.5,  1, 1, 0, 0,  0.5, 0.5, 1.5, 1.5]
