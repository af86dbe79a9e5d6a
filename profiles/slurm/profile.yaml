# SLURM profile: `snakemake --profile profiles/slurm`, run on the cluster's login
# node with the project's venv activated (every job inherits its PATH, so each
# job's `flycast` is the same installed package). Needs
# `pip install snakemake-executor-plugin-slurm` (in the `test` extras).
#
# Every rule becomes one SLURM job (the sweep is already split into
# workflow.sweep_chunks jobs of cells); Snakemake submits them with sbatch as
# their inputs appear and watches them with squeue.
#
# Point it at your lab's cluster: uncomment slurm_partition (and, where jobs
# are charged to an account, slurm_account, and delete `slurm-no-account`)
# under default-resources, or give them on the command line, e.g.
#   snakemake --profile profiles/slurm --default-resources slurm_partition=short \
#       slurm_account=mylab mem_mb=1000 runtime=15
# (a command-line --default-resources replaces the whole list below).
executor: slurm
jobs: 100                      # jobs queued or running at once
slurm-status-command: squeue   # the cluster needs no accounting database (sacct); squeue
                               # must keep finished jobs for a while (slurm.conf MinJobAge,
                               # default 300 s)
slurm-no-account: true         # submit without --account; delete where an account is required
latency-wait: 60               # [s] a job's outputs may take this long to show on a shared FS
rerun-incomplete: true         # as in profiles/default: a killed run restarts cleanly
nolock: true
printshellcmds: true
default-resources:
  # slurm_partition: "<partition>"   # your lab's partition (default: the cluster's default)
  # slurm_account: "<account>"       # your lab's account (then delete slurm-no-account above)
  mem_mb: 1000                 # [MB] per job; a 2 s take's analysis peaks near 300 MB
  runtime: 15                  # [min] wall-time limit per job
# A synthetic take is simulated in about a second, less than a scheduler's cost
# per job (submission, the start of the job's own Snakemake, status polling:
# 5-30 s): the simulator records all takes of one loop iteration in one job
# (make_takes_K), and the analyses come in batches (workflow.analyze_batch).
# Per rule (threads are 1 everywhere): the simulation studies and the sweep's
# chunks run the rod simulator for minutes; the report renders figures and a PDF.
set-resources:
  study:
    mem_mb: 2000
    runtime: 60
  study_sweep_chunk:
    mem_mb: 2000
    runtime: 60
  study_sweep:
    mem_mb: 2000
    runtime: 15
  report:
    mem_mb: 2000
    runtime: 30
