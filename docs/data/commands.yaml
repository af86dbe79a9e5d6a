# The command that writes each file of docs/data/, from the repository's root ({out}: the file).
# rerun: test     -- the docs test runs it again and the quoted numbers must not drift;
#        research -- a long research script: `pytest -m slow tests/docs` reruns it;
#        timing   -- wall times of this machine: quoted, not rerun.
# timing: the paths of a file that are wall times (quoted, not compared on a rerun).

modes.json:
  command: flycast modes --json
  rerun: test
table2.json:
  command: flycast study iterations --quiet -o {out}
  rerun: test
table2-fixed-end.json:
  command: flycast study iterations --quiet --config {config} -o {out}
  config: {shaping: {interval_reading: fixed_end}}
  rerun: test
table2-sysid-paper.json:
  command: flycast study iterations --quiet --config {config} -o {out}
  config: {studies: {sysid_method: paper}}
  rerun: test
table2-fit-0.6s.json:
  command: flycast study iterations --quiet --config {config} -o {out}
  config: {studies: {fit_window_s: 0.6}}
  rerun: test
table2-from-rsp.json:
  command: flycast study iterations --quiet --config {config} -o {out}
  config: {studies: {peak_to_peak_reading: rsp}}
  rerun: test
shape-simulate-twin.json:
  command: flycast shape --simulate --cast forward --iteration 3 -o {tmp}/f.csv --json --quiet
  rerun: test
shape-simulate-ilc.json:
  command: flycast shape --simulate --cast forward --iteration 3 -o {tmp}/f.csv --json --quiet --config {config}
  config: {loop: {update: ilc}}
  rerun: test
shape-simulate-paper.json:
  command: flycast shape --simulate --cast forward --iteration 3 -o {tmp}/f.csv --json --quiet --config {config}
  config: {loop: {update: paper}}
  rerun: test
hidden-rods.json:
  command: python research/lab_loop_hidden_rods.py --jobs 2
  rerun: research
default-run.json:
  command: python research/default_run.py
  rerun: research
  timing: [wall_s]
robustness.json:
  command: flycast study robustness --quiet -o {out}
  rerun: test
budget.json:
  command: flycast study budget --quiet -o {out}
  rerun: test
montecarlo.json:
  command: flycast study montecarlo --quiet -o {out}
  rerun: test
bench-sim.json:
  command: python benchmarks/bench_sim.py
  rerun: timing
bench-robustness.json:
  command: python benchmarks/bench_robustness.py
  rerun: timing
bench-shape.json:
  command: python benchmarks/bench_shape.py
  rerun: timing
bench-twin-step.json:
  command: python benchmarks/bench_twin_step.py
  rerun: timing
bench-sweep.json:
  command: python benchmarks/bench_sweep.py
  rerun: timing
bench-montecarlo.json:
  command: python benchmarks/bench_montecarlo.py
  rerun: timing
bench-startup.json:
  command: python benchmarks/bench_startup.py
  rerun: timing
bench-analyze.json:
  command: python benchmarks/bench_analyze.py
  rerun: timing
