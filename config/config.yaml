# Configuration of the flycast-analysis workflow (`snakemake --cores 2`).
#
# One file drives both the workflow and the package: every `flycast` step gets
# `--config config/config.yaml`. The `workflow` section below is checked by
# workflow/schemas/config.schema.yaml; any other section overrides the
# package defaults (flycast_analysis/config/defaults.yaml: rod, arm, casts,
# simulation, export, tracks, analysis, shaping, limits, studies) and is
# checked by the package (an unknown key stops the run before any job, naming
# the key). Every key is documented in config/README.md.

workflow:
  raw_dir: data/raw               # real trials: every *.csv here is one Motive take
  trials_sheet: config/trials.tsv # optional per-trial metadata (tab-separated)
  synthetic:                      # the embedded default, used when raw_dir is empty
    enabled_when_no_raw: true
    casts: [forward, back]        # section 6.1 casts
    trials_per_condition: 3       # "before" (nominal) and "after" (shaped) trials per cast
    seed: 2026                    # base seed of rod perturbations and marker noise
    rod_perturbation_frac: 0.02   # +-2 % on k, c, m per trial [-]
    noise_mm: 0.1                 # marker noise sd [mm]
    format_version: "1.25"        # Motive 3.2 CSV
    units: mm
  shaping: true                   # shape the next trajectory per cast (flycast shape)
  studies: true                   # simulation studies (Table 2, Figs. 6-10, robustness) in the report
  study_names: [fig6, iterations, sweep, terminal-angle, rebound, robustness]
  analyze_batch: auto             # trials per analysis job: auto = one each up to 16 trials, else ~16 batch jobs
  sweep_chunks: 8                 # jobs the Fig. 8 sweep is split into (same numbers for any value)

# Package sections: any subset of flycast_analysis/config/defaults.yaml.
#
# The synthetic takes record 4.0 s from the cast start (package default 2.0 s,
# the paper's recording): a shaped cast's arm stops later (t_end := t_s + T;
# the robot's robust design has T = 3 damped periods, so ~2.3 s), and its
# peak-to-peak window (analysis.window_s = 1.2 s from the arm stop) and the free
# decay the "free" identification reads must fit in the record as the nominal
# cast's do, so that before and after are measured over the same W. Measured
# (forward cast, one robust shaping from one trial): 2.0 s records give a
# fallback window inside the correction (1.01 m); 4.0 s give 0.118 m. On 4.0 s
# records every trial of the default run reads the rod's zeta, 0.0108-0.0122
# before and after shaping (analysis.method: free; the rod's linear first mode:
# 0.011).
simulation:
  duration_s: 4.0
analysis:
  method: free   # issue 11: the free decay after the arm stop, so "after" trials report the rod's zeta
