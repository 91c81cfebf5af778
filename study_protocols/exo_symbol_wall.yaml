# Exo layer of the paper: the symbol-wall search task on the physical brace, knockout of three.
# Units: seconds. Names are snake_case; controller names are registry names.

name: exo_symbol_wall        # slug, unique among the bundled protocols
title: Exo layer - symbol wall, knockout of three controllers
version: 1                   # bump on any change; studies store a snapshot and its hash
layer: exo                   # vr (browser 3D scene) or exo (the physical brace)

# The pool; three controllers give two comparisons per participant, in a seeded random order.
controllers: [quadrant, vector, mlp]

tasks:
  - name: symbol_wall
    familiarization_s: 300           # five minutes before the first trial
    control_during_familiarization: false
    trial_s: 90                      # one controller trial
    trials_per_controller_presentation: 1

# Knockout with "no preference" allowed; a tie advances one of the two at random (recorded).
comparison:
  scheme: knockout
  allow_no_preference: true
  tie_policy: random_advance

# Symbols found, entered by the experimenter. The survivor of the first comparison is tried twice:
# its trials are averaged, then each participant's score vector is scaled to unit length.
scoring:
  source: entered
  normalization: l2          # l2 | max | sum | none
  average_repeats: true      # false: a repeated controller counts by its latest trial

# The participant only ever sees these labels, drawn per comparison.
blinding:
  labels: [A, B]
  experimenter_blinded: false

# Study seed; participant/task seeds derive from it (orders, presentation, labels, tie draws).
randomization:
  seed: 20250601
