# Sim layer: the autoregressive screening of controllers (spec D.3), the funnel's first layer.
# Units: metres and degrees. Controller names are registry variant names with shipped checkpoints.

name: sim_screening
title: Sim layer - autoregressive screening of the eight paper variants
version: 1
layer: sim                 # not a vr/exo study protocol: app.study skips it, app.screening reads it

controllers: [quadrant, vector, mlp, mlp-h16_16, lstm, lstm-h2, lstm-h16, lstm-h128]

# Held-out participants: the test split recorded in the controllers' model cards, or a list of ids.
held_out: from_cards

# The virtual participant: eyes aimed at the recorded focal points from the simulated head.
rollout:
  eye_offsets_m: [[-0.032, 0.0, -0.025], [0.032, 0.0, -0.025]]   # left, right, head frame
  head_origin_m: [0.0, 1.35, 0.0]                                # world; the recordings have none
  noise_deg: 0.5             # Gaussian aiming noise per eye and axis
  seed: 0
  start: recorded            # first head direction: recorded | forward (spec D.3 used forward)

# Rejection rule, per task, on the per-trial mean angle between simulated and recorded head.
# A controller passes only if every task meets every threshold.
thresholds:
  max_median_deg: 15.0
  max_iqr_deg: 10.0
  diverged_deg: 45.0         # a trial whose mean angle exceeds this has diverged
  max_diverged_fraction: 0.0
task_thresholds: {}
