"""Every command's default form over a directory of toolpaths: prints each command's exit
status and time, and fails (exit 1) if any ends in an internal error (exit 3), so that no
exit 3 hides behind the options the other benchmarks happen to use.

Run by hand: ``python benchmarks/default_forms.py DIR [-m MACHINE] [--units in ...]``
where DIR holds toolpaths (CSV, APT, G-code). Per toolpath: ``check``, ``check --path``,
``plan``, ``setup`` (``--evaluations 200``: the small budget), ``convert`` for G-code, then
``inspect`` and ``export`` of the log where ``plan`` wrote one; once: ``workspace`` (a coarse
grid) and ``batch`` of the directory. Extra arguments go to every toolpath command. Units per
file, unless ``--units`` is given: a name with ``nx_`` in inches, any other in mm (the units
of the real CAM toolpaths this was written for).
"""

import subprocess
import sys
import tempfile
import time
from pathlib import Path

SUFFIXES = (".csv", ".apt", ".cls", ".nc", ".ngc", ".mpf", ".h", ".tap")


def run(*args) -> tuple[int, float, str]:
    start = time.perf_counter()
    done = subprocess.run(["pmcam", *map(str, args)], capture_output=True, text=True)
    last = (done.stderr.strip().splitlines() or done.stdout.strip().splitlines() or [""])[-1]
    return done.returncode, time.perf_counter() - start, last


def main(argv):
    directory, extra = Path(argv[0]), list(argv[1:])
    out = Path(tempfile.mkdtemp(prefix="pmcam-forms-"))
    files = sorted(p for p in directory.iterdir() if p.suffix.lower() in SUFFIXES)
    internal = []

    def report(label, result):
        code, seconds, last = result
        print(f"  {label:<34} exit {code}  {seconds:7.1f} s  {last[:110]}")
        if code == 3:
            internal.append((label, last))
    for path in files:
        options = extra + ([] if "--units" in extra else ["--units", "in" if path.name.startswith("nx_") else "mm"])
        print(path.name)
        report("check", run("check", path, *options))
        report("check --path", run("check", path, "--path", *options))
        log = out / f"{path.stem}.mcap"
        report("plan", run("plan", path, "-o", log, *options))
        report("setup --evaluations 200", run("setup", path, "-o", out / f"{path.stem}-setup.toml",
                                              "--evaluations", "200", *options))
        if path.suffix.lower() not in (".csv", ".apt", ".cls"):
            report("convert", run("convert", path, "-o", out / f"{path.stem}-poses.csv", *options))
        if log.exists():
            report("inspect", run("inspect", log))
            report("export", run("export", log, "-o", out / path.stem))
    report("workspace (coarse)", run("workspace", "-o", out / "ws", "--step", "0.2"))
    report("batch", run("batch", *files, "-o", out / "batch", *extra, "--units", "mm"))
    print(f"outputs in {out}; internal errors: {len(internal)}")
    return 1 if internal else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
