# Configuration of the flycast-analysis workflow (`snakemake --cores 2`).
#
# Any key of the package defaults (flycast_analysis/config/defaults.yaml: rod, arm,
# casts, simulation, export, tracks, analysis, shaping, loop, limits, studies,
# workflow) may be set here; the rest keep their defaults. Every flycast step reads
# the merged result (results/config/resolved.yaml). A bad key or value stops the run
# before any job, naming the dotted key. Every key is documented in config/README.md.

workflow:
  raw_dir: data/raw               # the lab's takes: every *.csv (Motive) and *.c3d here is one take
  trials_sheet: config/trials.tsv # optional per-take metadata (tab-separated)
  casts: [forward, back]          # the casts the lab runs (section 6.1)
  synthetic:                      # the bundled simulator playing the lab, when raw_dir is empty
    enabled_when_no_raw: true     # false: an empty raw folder plans the lab's first takes
  synthetic_iterations: 3         # the loop's iterations the simulator plays (takes of files 0...3)
  studies: true                   # the simulation studies (Table 2, Figs. 6-10, robustness)

# The synthetic takes record 4.0 s from the cast start (package default 2.0 s, the
# paper's recording): a shaped cast's arm stops later (the twin's correction lasts two
# damped periods from the RSP, ~1.7 s; its slow probe ~1.9 s), and the peak-to-peak
# window (analysis.window_s = 1.2 s from the arm stop) and the free decay the "free"
# identification reads must fit in the record as the nominal cast's do.
simulation:
  duration_s: 4.0

loop:
  update: twin     # paper | ilc | twin (the default; see config/README.md)
  repeats: 2       # takes of each iteration's file; the twin adds its two probes
