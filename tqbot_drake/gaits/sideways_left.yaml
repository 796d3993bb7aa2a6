# Sideways to the left (thesis §4.5): hips still, the shoulders stepping the feet sideways, knees
# lifting the swinging legs. Our shoulder convention mirrors the sides (positive = outward), so
# moving both feet the same way in the world puts the right shoulders half a cycle from the left.
# Adapted to our model (measured, 5 s runs): the thesis's support pattern (front and rear pairs
# half a cycle apart) leaves the robot on two feet of one end at a time and it does not move
# sideways (0.02 m); stepping diagonally (the trot's pairs: LF with RR, RF with LR), shoulder
# amplitude 0.15 rad and the knees' lift at their hip's phase, it moves 0.36 m left in 5 s.
name: sideways_left
source: thesis §4.5; support pattern, amplitudes and knee timing adapted (measured)
frequency: {stance: 1.0, swing: 1.0}
amplitude:
  stance: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.15, hip: 0.0, knee: 0.0}
  swing: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.15, hip: 0.0, knee: 0.3}
# Hips LF, LR, RF, RR = 0.5, 1.5, 1.5, 0.5 (diagonal pairs); left shoulders at their hip's phase
# (abducting, i.e. moving left, during swing), right shoulders half a cycle later (adducting,
# also moving left); knees at their hip's phase.
phase_lags_pi: [0, 0, 0,  0.5, 1.5, 0.5, 1.5,  0.5, 1.5, 1.5, 0.5,  0.5, 1.5, 1.5, 0.5]
