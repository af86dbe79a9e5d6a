"""The workflow on a real (one-node) SLURM cluster, through snakemake-executor-plugin-slurm.

The test installs Debian's ``slurm-wlm`` and ``munge`` where they are missing
(it needs root and apt-get for that; without both it skips, naming what is
missing), writes a one-node ``slurm.conf`` on 127.0.0.1 in a temporary folder,
starts ``munged``, ``slurmctld`` and ``slurmd`` on it, and runs the default
workflow in a copy of the project with ``--profile profiles/slurm``, reduced
through the config: the loop's first step, two studies (a 3 x 2 sweep in 3
chunks, n_max 1); the local comparison run (``profiles/default``, 2 cores) uses the
same config. The tables, the analyses, the shaped trajectories and the study
JSONs of the two runs must be byte-identical, every job must have gone
through SLURM, and none may have failed. The daemons it started are stopped
by their pid files.

Why a link in /run/slurm/conf: the plugin's job step drops every ``SLURM_*``
variable (SLURM_CONF too) before its ``srun``, which then looks for
/etc/slurm/slurm.conf and next /run/slurm/conf/slurm.conf (where a
"configless" compute node keeps its copy). The test links the temporary
slurm.conf there while it runs (only if nothing is there) and removes the link.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import paths
import pytest
import yaml

pytestmark = [pytest.mark.slurm, pytest.mark.workflow]

REPO = paths.REPO
VENV_BIN = Path(sys.executable).parent
DAEMONS = ("munged", "slurmctld", "slurmd")
CLIENTS = ("sbatch", "squeue", "scontrol", "srun", "sinfo")
RUN_CONF = Path("/run/slurm/conf")


def _missing() -> list[str]:
    return [b for b in (*DAEMONS, *CLIENTS) if shutil.which(b, path=_sbin_path()) is None]


def _sbin_path() -> str:
    return os.pathsep.join([os.environ.get("PATH", ""), "/usr/sbin", "/sbin"])


def _install_slurm() -> None:
    """apt-get install slurm-wlm munge (Debian's packages), or skip when that is impossible."""
    if not _missing():
        return
    if os.geteuid() != 0 or shutil.which("apt-get") is None:
        pytest.skip(f"SLURM/munge programs missing ({', '.join(_missing())}), no root + apt-get")
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    for cmd in (
        ["apt-get", "update"],
        ["apt-get", "install", "-y", "--no-install-recommends", "slurm-wlm", "munge"],
    ):
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900)
        assert proc.returncode == 0, f"{' '.join(cmd)} failed:\n{proc.stderr[-3000:]}"
    assert not _missing(), f"still missing after apt-get install: {_missing()}"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _mem_mb() -> int:
    for line in Path("/proc/meminfo").read_text().splitlines():
        if line.startswith("MemTotal:"):
            return int(line.split()[1]) // 1024
    return 4096  # pragma: no cover


def _slurm_conf(d: Path, host: str) -> str:
    # The node offers 90 % of the memory: slurmd drains a node that has less than
    # its RealMemory; the profile asks for at most 2000 MB per job.
    mem = max(2000, int(0.9 * _mem_mb()))
    return f"""\
ClusterName=flycasttest
SlurmctldHost={host}(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket={d}/munge/munge.socket
CredType=cred/munge
SlurmctldPort={_free_port()}
SlurmdPort={_free_port()}
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/slurmctld.pid
SlurmdPidFile={d}/slurmd.pid
SlurmctldLogFile={d}/slurmctld.log
SlurmdLogFile={d}/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MinJobAge=600
NodeName={host} NodeAddr=127.0.0.1 CPUs={os.cpu_count() or 1} RealMemory={mem} State=UNKNOWN
PartitionName=debug Nodes={host} Default=YES MaxTime=INFINITE State=UP
"""


def _stop(pid_file: Path) -> None:
    """SIGTERM the daemon whose pid is in ``pid_file`` (if any), then wait up to 20 s."""
    try:
        pid = int(pid_file.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return
    try:
        os.kill(pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    for _ in range(200):
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.1)
    os.kill(pid, signal.SIGKILL)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory) -> Iterator[dict[str, str]]:
    """A running one-node cluster; yields the environment for its client commands."""
    _install_slurm()
    d = tmp_path_factory.mktemp("slurm")
    for sub in ("state", "spool", "munge"):
        (d / sub).mkdir()
    (d / "munge").chmod(0o700)
    key = d / "munge" / "munge.key"
    key.write_bytes(os.urandom(1024))
    key.chmod(0o400)
    host = socket.gethostname().split(".")[0]
    conf = d / "slurm.conf"
    conf.write_text(_slurm_conf(d, host))
    env = {**os.environ, "SLURM_CONF": str(conf), "PATH": f"{VENV_BIN}{os.pathsep}{_sbin_path()}"}
    linked = False
    made: list[Path] = []
    started: list[Path] = []
    try:
        if RUN_CONF.exists() or RUN_CONF.is_symlink():
            pytest.fail(f"{RUN_CONF} exists (a SLURM node?): the test will not replace it")
        made = [p for p in (RUN_CONF.parent, RUN_CONF) if not p.exists()]
        RUN_CONF.mkdir(parents=True)
        (RUN_CONF / "slurm.conf").symlink_to(conf)
        linked = True
        m = d / "munge"
        daemons = [
            (
                [
                    "munged",
                    "--force",
                    f"--socket={m}/munge.socket",
                    f"--key-file={key}",
                    f"--log-file={m}/munged.log",
                    f"--pid-file={m}/munged.pid",
                    f"--seed-file={m}/munged.seed",
                ],
                m / "munged.pid",
            ),
            (["slurmctld", "-f", str(conf)], d / "slurmctld.pid"),
            (["slurmd", "-f", str(conf)], d / "slurmd.pid"),
        ]
        for cmd, pid_file in daemons:
            started.append(pid_file)
            proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=60)
            assert proc.returncode == 0, f"{cmd[0]} did not start: {proc.stderr[-2000:]}"
            for _ in range(100):  # the daemon writes its pid file once it runs
                if pid_file.exists():
                    break
                time.sleep(0.1)
        state = ""
        for _ in range(120):
            out = subprocess.run(
                ["sinfo", "-h", "-o", "%T"], capture_output=True, text=True, env=env
            )
            state = out.stdout.strip()
            if state == "idle":
                break
            time.sleep(0.5)
        assert state == "idle", f"node not idle after 60 s: {state!r}\n" + "\n".join(
            p.read_text()[-1500:] for p in (d / "slurmctld.log", d / "slurmd.log") if p.exists()
        )
        yield env
    finally:
        for pid_file in reversed(started):
            _stop(pid_file)
        if linked:
            (RUN_CONF / "slurm.conf").unlink(missing_ok=True)
        for p in reversed(made):  # the folders it made (/run/slurm/conf, maybe /run/slurm)
            if p.is_dir():
                p.rmdir()


def _workspace(dest: Path) -> Path:
    """A user's copy of the project with the default config, the studies reduced."""
    dest.mkdir(parents=True)
    shutil.copy2(REPO / "Snakefile", dest / "Snakefile")
    for sub in ("workflow", "config", "profiles"):
        shutil.copytree(REPO / sub, dest / sub, ignore=shutil.ignore_patterns("__pycache__"))
    (dest / "data" / "raw").mkdir(parents=True)
    cfg_path = dest / "config" / "config.yaml"
    cfg = yaml.safe_load(cfg_path.read_text())
    cfg["workflow"]["sweep_chunks"] = 3
    # the loop's first step (iteration 0's takes, their analyses, the file they make): a
    # scheduler's cost per job (~14 s on this one-node cluster) is paid once per step
    # of the loop, and the later iterations are the same rules again
    cfg["workflow"]["synthetic_iterations"] = 0
    # one study job and the sweep's chunks and gathering: the other studies add nothing a
    # scheduler test needs (more jobs of the same rule)
    cfg["workflow"]["study_names"] = ["iterations", "sweep"]
    cfg["studies"] = {
        "n_max": 1,
        "sweep_n_gamma": 3,
        "sweep_n_beta": 2,
        "sweep_n_max": 1,
        "terminal_angle_scales_deg": [80.0, 100.0],
        "terminal_angle_n_max": 1,
        "rebound_n_max": 1,
    }
    cfg_path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return dest


def _snakemake(ws: Path, env: dict[str, str], *args: str) -> subprocess.CompletedProcess:
    snakemake = shutil.which("snakemake", path=env["PATH"])
    assert snakemake is not None
    proc = subprocess.run(
        [snakemake, *args], cwd=ws, capture_output=True, text=True, env=env, timeout=1800
    )
    if proc.returncode != 0:
        logs = "\n".join(f"--- {p}\n{p.read_text()[-1500:]}" for p in sorted(ws.rglob("*.log")))
        pytest.fail(f"snakemake {args} failed:\n{proc.stderr[-5000:]}\n{logs[-8000:]}")
    return proc


def _compared(ws: Path) -> list[Path]:
    """The results the two runs must share, byte for byte (relative paths)."""
    patterns = (
        "results/tables/*.csv",
        "results/analysis/*.json",
        "results/trajectories/*",
        "results/studies/*.json",
        "results/studies/sweep/sweep.csv",
    )
    return sorted(p.relative_to(ws) for pat in patterns for p in ws.glob(pat))


def test_default_workflow_on_slurm_matches_a_local_run(cluster, tmp_path):
    env = cluster
    local = _workspace(tmp_path / "local")
    t0 = time.perf_counter()
    _snakemake(local, env)  # profiles/default: 2 local cores
    t1 = time.perf_counter()
    on_slurm = _workspace(tmp_path / "slurm")
    proc = _snakemake(
        on_slurm,
        env,
        "--profile",
        "profiles/slurm",
        "--slurm-init-seconds-before-status-checks",
        "2",
        "--seconds-between-status-checks",
        "2",
    )
    print(f"local run {t1 - t0:.1f} s, SLURM run {time.perf_counter() - t1:.1f} s")
    # every job went through SLURM: as many completed SLURM jobs as Snakemake
    # submitted (squeue keeps finished jobs for MinJobAge), none failed
    submitted = (proc.stdout + proc.stderr).count("has been submitted with SLURM jobid")
    jobs = subprocess.run(
        ["squeue", "-h", "-t", "all", "-o", "%i %T"], capture_output=True, text=True, env=env
    ).stdout.split("\n")
    states = [line.split()[1] for line in jobs if line.strip()]
    assert submitted >= 10, proc.stderr[-3000:]
    assert states.count("COMPLETED") >= submitted, states
    assert not [s for s in states if s not in ("COMPLETED",)], states
    names = _compared(local)
    tables = {n.name for n in names if n.parts[1] == "tables"}
    assert tables == {
        "next_trials.csv",
        "peak_to_peak.csv",
        "peak_to_peak_summary.csv",
        "rejected.csv",
    }
    assert any(n.name == "sweep.json" for n in names)
    assert _compared(on_slurm) == names
    differ = [str(n) for n in names if (local / n).read_bytes() != (on_slurm / n).read_bytes()]
    assert differ == []
