"""Benchmark output that is kept: every table a benchmark prints also goes to
``benchmarks/results/NAME.txt``, headed by the date and the machine (CPU, cores, memory,
Python and the versions of the packages that set the speed).

    with results.record("micro", argv):
        print(...)

Measured numbers live there (and in the printed output), not in docstrings.
"""

from __future__ import annotations

import contextlib
import datetime
import importlib.metadata
import io
import os
import platform
import sys
import tempfile

DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")
#: complete runs of one command line kept in a results file, the newest last: a run of a
#: subset of cases (or of one size) adds its tables below the earlier ones instead of replacing
#: what they measured, and only runs of the same command line are dropped (the oldest first)
KEEP_RUNS = 6
#: the first line of every run's header
RUN_MARK = "# python benchmarks/"
PACKAGES = ("numpy", "scipy", "scikit-fem", "gmsh", "pypardiso", "mkl", "pyamg", "threadpoolctl", "dask",
            "lammps")


def _cpu() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _memory_gb() -> str:
    try:
        return f"{os.sysconf('SC_PAGE_SIZE') * os.sysconf('SC_PHYS_PAGES') / 2**30:.1f} GB"
    except (ValueError, OSError, AttributeError):
        return "unknown"


def _load() -> str:
    try:
        return " ".join(f"{v:.1f}" for v in os.getloadavg())
    except OSError:
        return "unknown"


def header(name: str, argv) -> str:
    versions = []
    for p in PACKAGES:
        try:
            versions.append(f"{p} {importlib.metadata.version(p)}")
        except importlib.metadata.PackageNotFoundError:
            versions.append(f"{p} -")
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    return "\n".join([
        f"# python benchmarks/{os.path.basename(sys.argv[0]) or name + '.py'} {' '.join(argv)}".rstrip(),
        f"# date: {now}",
        f"# machine: {_cpu()}, {os.cpu_count()} cores, {_memory_gb()}, {platform.system()} {platform.machine()}",
        f"# load average at the start (other work on the machine): {_load()}",
        f"# python {platform.python_version()} ({sys.prefix})",
        f"# {', '.join(versions)}",
        "",
    ])


class _Tee(io.TextIOBase):
    def __init__(self, *streams):
        self.streams = streams

    def write(self, s):
        for st in self.streams:
            st.write(s)
            st.flush()
        return len(s)

    def flush(self):
        for st in self.streams:
            st.flush()


def _runs(path: str) -> list[str]:
    """The runs in a results file, oldest first: blocks starting at a :data:`RUN_MARK` line,
    or at the ``# ----`` lines just above it (a note added by hand); text before the first
    run stays with it."""
    try:
        with open(path) as f:
            lines = f.readlines()
    except FileNotFoundError:
        return []
    starts = []
    for k, line in enumerate(lines):
        if line.startswith(RUN_MARK):
            j = k  # a note headed "# ----" just above a run (blank lines between) belongs to it
            while j > 0 and (lines[j - 1].startswith("# ----") or not lines[j - 1].strip()):
                j -= 1
            while j < k and not lines[j].startswith("# ----"):
                j += 1
            starts.append(j)
    starts = [0] + starts[1:] if starts else [0]
    return ["".join(lines[a:b]) for a, b in zip(starts, starts[1:] + [len(lines)])]


def _command(run: str) -> str:
    """The command line of a run (the first line of its header)."""
    return next((line.strip() for line in run.splitlines() if line.startswith(RUN_MARK)), "")


@contextlib.contextmanager
def record(name: str, argv=None, path: str | None = None):
    """Print to the terminal and to ``benchmarks/results/NAME.txt`` (or ``path``) at once.

    The rows go to ``NAME.txt.<unique>.partial`` (one per run) as the run goes; when the run completes, the earlier
    complete runs in ``NAME.txt`` (of those with this run's command line at most ``KEEP_RUNS -
    1``, the newest; every run of another command line) and this one below them replace the file: a run that fails or is stopped (or only prints ``--help``)
    leaves the file as it was, and a run of some cases never erases another run's."""
    argv = sys.argv[1:] if argv is None else list(argv)
    path = path or os.path.join(DIR, f"{name}.txt")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    # one partial file per run: runs of the same benchmark going at once (cases split over
    # processes) wrote into one shared NAME.txt.partial, and the first to finish published
    # the others' rows interleaved with its own, NUL bytes between
    fd, partial = tempfile.mkstemp(prefix=os.path.basename(path) + ".", suffix=".partial",
                                   dir=os.path.dirname(path))
    with os.fdopen(fd, "w") as f:
        f.write(header(name, argv) + "\n")
        old = sys.stdout
        sys.stdout = _Tee(old, f)
        try:
            yield path
        finally:
            sys.stdout = old
    with open(partial) as f:
        new = f.read()
    # a results file holds the runs of several command lines (cases, sizes, variants) that the
    # README cites; keeping the newest few of all of them dropped another command's runs
    earlier = _runs(path)
    same = [k for k, r in enumerate(earlier) if _command(r) == _command(new)]
    drop = set(same[:max(len(same) - (KEEP_RUNS - 1), 0)])
    earlier = [r for k, r in enumerate(earlier) if k not in drop]
    with open(partial, "w") as f:
        f.write("".join(r.rstrip("\n") + "\n\n" for r in earlier) + new)
    os.replace(partial, path)
    print(f"(written to {os.path.relpath(path)})")


def set_constants(settings, *modules):
    """Set module constants from ``NAME=VALUE`` strings (a benchmark's ``--set``), each in the
    first of ``modules`` that has it, converted to the type of its current value; an unknown
    name ends the run naming the modules searched."""
    for kv in settings:
        name, _, value = kv.partition("=")
        mod = next((m for m in modules if hasattr(m, name)), None)
        if mod is None:
            raise SystemExit(f"--set {kv}: no constant {name} in {' or '.join(m.__name__ for m in modules)}")
        setattr(mod, name, type(getattr(mod, name))(float(value)))
