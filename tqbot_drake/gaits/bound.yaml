# Bound: front pair and rear pair in phase. Thesis Tables 4.1–4.3, 5.1.
# Adapted to our model (measured, 5 s runs): with the thesis's spine pitch (0.175 rad) the
# segments strike the ground within 5 s whatever the knee timing; with the spine still and the
# thesis's knee lags it bounds *backward* 0.55 m; with the spine still and the knees' lags
# shifted by π/2 it bounds forward 0.87 m.
name: bound
source: thesis Tables 4.1, 4.2, 4.3, 5.1; spine pitch and knee lags adapted (measured)
frequency: {stance: 1.0, swing: 1.0}
amplitude:
  stance: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.025, hip: 0.52, knee: -0.1}
  swing: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.025, hip: 0.52, knee: 0.262}
offset:
  hip: {LF: 0.087, RF: 0.087, LR: -0.087, RR: -0.087}
  knee: {LF: 0.0, RF: 0.0, LR: -0.1745, RR: -0.1745}
phase_lags_pi: [0, 0.5, 0,  0, 1, 0, 1,  1.5, 0.5, 1.5, 0.5,  0.5, 1.5, 0.5, 1.5]
