# Small config of the workflow test (tests/test_workflow.py): one cast, one
# synthetic trial per condition, no simulation studies.
workflow:
  raw_dir: data/raw
  trials_sheet: config/trials.tsv
  synthetic:
    enabled_when_no_raw: true
    casts: [forward]
    trials_per_condition: 1
    seed: 7
    rod_perturbation_frac: 0.02
    noise_mm: 0.1
    format_version: "1.25"
    units: mm
  shaping: true
  studies: false
# as config/config.yaml: records long enough for the robust design's longer interval
simulation:
  duration_s: 4.0
analysis:
  method: free
