# Small config of the workflow tests (tests/workflow/): one cast, the simulator playing
# the lab for one iteration (one repeat and the twin's two probes per iteration), no
# simulation studies.
workflow:
  raw_dir: data/raw
  trials_sheet: config/trials.tsv
  casts: [forward]
  synthetic:
    seed: 7
  synthetic_iterations: 1
  studies: false
# as config/config.yaml: records long enough for the shaped files and their window
simulation:
  duration_s: 4.0
loop:
  repeats: 1
