# VR layer of the paper: the four browser-scene tasks, each run as a knockout of four controllers.
# Units: seconds. Names are snake_case; controller names are registry names.

name: vr_four_tasks          # slug, unique among the bundled protocols
title: VR layer - four gaze tasks, knockout of four controllers
version: 1                   # bump on any change; studies store a snapshot and its hash
layer: vr                    # vr (browser 3D scene) or exo (the physical brace)

# The pool compared in every task; each participant meets them in their own seeded random order.
controllers: [quadrant, vector, mlp, lstm]

# Run in this order. Per task: familiarization (no controller moves the view), then n-1 comparisons
# of two timed trials each.
tasks:
  - name: linear_pursuit
    familiarization_s: 30            # 0 = none
    control_during_familiarization: false
    trial_s: 30                      # one controller trial
    trials_per_controller_presentation: 1
  - name: arc_pursuit
    familiarization_s: 30
    control_during_familiarization: false
    trial_s: 30
    trials_per_controller_presentation: 1
  - name: rapid_search
    familiarization_s: 30
    control_during_familiarization: false
    trial_s: 30
    trials_per_controller_presentation: 1
  - name: rapid_search_avoidance
    familiarization_s: 30
    control_during_familiarization: false
    trial_s: 30
    trials_per_controller_presentation: 1

# Knockout: the preferred controller of each pair meets the next one. "No preference" advances one
# of the two at random (the draw is recorded) and the task's point is split among the tied ones.
comparison:
  scheme: knockout
  allow_no_preference: true
  tie_policy: random_advance

# VR scores come from the task engine (hits / possible); they are reported as they are.
scoring:
  source: task_engine
  normalization: none        # l2 | max | sum | none
  average_repeats: true      # mean of a controller's trials when it meets several challengers (false: its latest)

# The participant only ever sees these labels, drawn per comparison.
blinding:
  labels: [A, B]
  experimenter_blinded: false

# Study seed; participant/task seeds derive from it (orders, presentation, labels, tie draws).
randomization:
  seed: 20250403
