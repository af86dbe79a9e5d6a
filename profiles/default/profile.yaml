# Default workflow profile, found by Snakemake in profiles/default/: plain
# `snakemake` runs on the 2 cores of the lab machine.
#
# A run killed midway (SIGKILL, power cut) restarts with a plain `snakemake`:
# the jobs left unfinished are rerun (rerun-incomplete), no partial file is
# ever taken as an input (every output is written atomically: a temporary file,
# then a rename), and Snakemake's directory lock is off (nolock), because a
# killed run leaves a stale lock that would otherwise need `snakemake --unlock`.
# The workflow takes its own lock instead (flycast_analysis/run_lock.py: a flock
# on .snakemake/flycast-run.lock, released by the kernel when the run ends, even
# by SIGKILL): a second live run in the same folder stops before any job.
cores: 2
rerun-incomplete: true
nolock: true
printshellcmds: true
