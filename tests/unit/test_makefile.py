"""The Makefile hands the experiment only the options a user gives, so that the
experiment's own defaults (`alex experiment paper --help`) are the only ones."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="needs make")


# not make test's own make, and none of the options from a user's shell
UNSET = {
    "MAKEFLAGS",
    "GNUMAKEFLAGS",
    "MAKELEVEL",
    "MFLAGS",
    "LEARNER",
    "BEAM",
    "OBSTACLES",
    "NUDGES",
    "CORRECTION_NUDGES",
    "SET",
}


def make_env() -> dict[str, str]:
    """This process's environment without `UNSET`, for a make of the tests' own."""
    return {k: v for k, v in os.environ.items() if k not in UNSET}


def dry_run(*words: str) -> str:
    """The command `make -n` would run for a target (the venv stamp made up to date)."""
    run = subprocess.run(
        [
            "make",
            "--no-print-directory",
            "-n",
            "-o",
            ".venv/.installed",
            "-o",
            ".venv/.installed-run",
            *words,
        ],
        cwd=ROOT,
        env=make_env(),
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    return " ".join(run.stdout.split())


def test_demo_without_options_leaves_the_defaults_to_the_experiment():
    assert dry_run("demo") == ".venv/bin/alex experiment paper --out results/paper"


def test_demo_passes_each_option_given_and_no_other():
    cmd = dry_run("demo", "LEARNER=spec", "BEAM=20:5")
    assert cmd == ".venv/bin/alex experiment paper --learner spec --beam 20:5 --out results/paper"
    cmd = dry_run("demo", "CORRECTION_NUDGES=0.1,0.1,0,0")
    assert cmd == (
        ".venv/bin/alex experiment paper --correction-nudges 0.1,0.1,0,0 --out results/paper"
    )


def test_validate_passes_the_options_to_the_inprocess_runs():
    cmd = dry_run(
        "validate", "SET=validation-16", "OBSTACLES=grey", "NUDGES=0", "CORRECTION_NUDGES=0"
    )
    assert cmd.endswith(
        "-m benchmarks.paper_replicates --set validation-16 -- --obstacles grey "
        "--nudges 0 --correction-nudges 0"
    )
    assert "--learner" not in cmd


def test_demo_installs_what_runs_only_and_test_the_dev_tools_too():

    def install(target: str) -> str:  # as if pyproject.toml had just changed
        run = subprocess.run(
            ["make", "--no-print-directory", "-n", "-W", "pyproject.toml", target],
            cwd=ROOT,
            env=make_env(),
            capture_output=True,
            text=True,
        )
        assert run.returncode == 0, run.stderr
        return next(line for line in run.stdout.splitlines() if "pip install" in line)

    assert install("demo").endswith("pip install -q -e .")
    assert install("test").endswith("pip install -q -e '.[dev]'")


def test_after_make_test_make_demo_installs_nothing_more(tmp_path):
    venv = tmp_path / "venv"
    venv.mkdir()

    def make(*words: str) -> int:  # `true` stands in for python, pip and pytest
        return subprocess.run(
            ["make", "--no-print-directory", f"VENV={venv}", "PY=true", "PYTHON=true", *words],
            cwd=ROOT,
            env=make_env(),
            capture_output=True,
            text=True,
        ).returncode

    run_stamp = str(venv / ".installed-run")
    assert make("-q", run_stamp) != 0  # nothing installed yet
    assert make("test") == 0
    assert make("-q", run_stamp) == 0  # the full install counts for make demo too
