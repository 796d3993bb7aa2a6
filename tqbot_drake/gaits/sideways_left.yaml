# Sideways to the left (thesis §4.5): hips still, front and rear pairs half a cycle apart, left
# and right shoulders moving the feet the same way in the world, knees lifting the swinging legs.
# Our shoulder convention mirrors the sides (positive = outward), so "in phase" in the world is
# the right shoulders half a cycle from the left ones. Amplitudes assumed.
name: sideways_left
source: thesis §4.5; amplitudes and frequency assumed
frequency: {stance: 1.0, swing: 1.0}
amplitude:
  stance: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.1, hip: 0.0, knee: 0.0}
  swing: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.1, hip: 0.0, knee: 0.3}
# Hips LF, LR, RF, RR = 0.5, 1.5, 0.5, 1.5 (front and rear pairs); left shoulders at their hip's
# phase (abducting, i.e. moving left, during swing), right shoulders half a cycle later
# (adducting, also moving left); knees π/2 ahead of their hip.
phase_lags_pi: [0, 0, 0,  0.5, 1.5, 1.5, 0.5,  0.5, 1.5, 0.5, 1.5,  1, 0, 1, 0]
