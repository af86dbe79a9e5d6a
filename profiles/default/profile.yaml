# Default workflow profile, found by Snakemake in profiles/default/: plain
# `snakemake` runs on the 2 cores of the lab machine.
#
# A run killed midway (SIGKILL, power cut) restarts with a plain `snakemake`:
# the jobs left unfinished are rerun (rerun-incomplete), no partial file is
# ever taken as an input (every output is written atomically: a temporary file,
# then a rename), and Snakemake's directory lock is off (nolock), because a
# killed run leaves a stale lock that would otherwise need `snakemake --unlock`.
# The price: do not start two runs in the same folder at the same time.
cores: 2
rerun-incomplete: true
nolock: true
printshellcmds: true
