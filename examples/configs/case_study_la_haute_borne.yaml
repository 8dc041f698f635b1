# Open-loop case study (the paper's Table 1) on La Haute Borne: train Jan-Aug, test Sep-Dec.
#   casadi-wake case-study --config examples/configs/case_study_la_haute_borne.yaml --out results/case_lhb
model:
  power_exponent: 2.0
  negative_kw: allow
data:
  source: calibration
bins:
  speeds_ms: [7.0]
table:
  strategies: [a0_det, a0_param, a5_param]
  yaw_error: from_bins
case_study:
  name: la_haute_borne
  train: ["2014-01-01", "2014-09-01"]
  test: ["2014-09-01", "2015-01-01"]
  max_test_samples: 500
seed: 0
