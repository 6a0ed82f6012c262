"""The command line from a regular (non-editable) install, run in a folder that holds a
``training/`` package of the user's own: only ``quadform train`` needs our ``training``.

The wheel is built from this checkout and installed without dependencies into a fresh venv
outside it; the dependencies come from the running interpreter's site-packages (a ``.pth``
line, which does not activate this checkout's editable install)."""

import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow


def _run(args, cwd, timeout=300, **kwargs):
    env = dict(os.environ, PYTHONPATH="", QUADFORM_DEBUG="")
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env, **kwargs)


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(python, quadform script, a folder holding the user's own ``training`` package)."""
    base = tmp_path_factory.mktemp("installed")
    isolation = []
    try:
        import setuptools

        if int(setuptools.__version__.split(".")[0]) >= 77:  # the build backend pyproject.toml asks for
            isolation = ["--no-build-isolation"]
    except ImportError:
        pass
    build = _run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", *isolation, "-q", "-w", str(base / "dist"), str(ROOT)],
        cwd=base,
    )
    assert build.returncode == 0, build.stderr
    (wheel,) = (base / "dist").glob("quadform_env-*.whl")
    venv = base / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    install = _run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "-q", str(wheel)], base
    )
    assert install.returncode == 0, install.stderr
    site = Path(
        _run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], base).stdout.strip()
    )
    (site / "_outer_dependencies.pth").write_text(sysconfig.get_path("purelib") + "\n")
    user = base / "project"
    (user / "training").mkdir(parents=True)
    (user / "training" / "__init__.py").write_text('"""The user\'s own training package."""\n')
    return python, venv / "bin" / "quadform", user


def test_the_install_is_the_wheel_not_this_checkout(installed):
    python, _, user = installed
    code = "import quadform_env, baselines, training.train; print(quadform_env.__file__, training.train.__file__)"
    out = _run([str(python), "-c", code], cwd=user.parent)  # not in the user's folder: our training
    assert out.returncode == 0, out.stderr
    for path in out.stdout.split():
        assert "site-packages" in path and not path.startswith(str(ROOT)), path


def test_cli_works_beside_a_training_folder(installed):
    python, quadform, user = installed
    # the console script, and ``python -m``, which puts the current folder (and its training/) first on sys.path
    for launcher in ([str(quadform)], [str(python), "-m", "quadform_env.cli"]):
        cert = _run([*launcher, "certificate", "--topology", "ring", "--followers", "4"], cwd=user)
        assert cert.returncode == 0, cert.stderr
        assert "feedforward  position (feedforward): stable" in cert.stdout
        for command in ("eval", "video", "train", "bench", "demo"):
            shown = _run([*launcher, command, "--help"], cwd=user)
            assert shown.returncode == 0 and "--" in shown.stdout, shown.stderr
    # eval imports baselines.evaluation and resolves the policy (a wrong name: one line, no traceback)
    wrong = _run([str(python), "-m", "quadform_env.cli", "eval", "--policy", "nope"], cwd=user)
    assert wrong.returncode == 2 and "Traceback" not in wrong.stderr, wrong.stderr
    assert wrong.stderr.startswith("quadform eval: error: --policy must be one of")


def test_train_names_the_folder_that_shadows_our_training(installed):
    python, _, user = installed
    run = _run([str(python), "-m", "quadform_env.cli", "train", "--timesteps", "10"], cwd=user)
    assert run.returncode == 2 and len(run.stderr.strip().splitlines()) == 1, run.stderr
    assert "shadows" in run.stderr and str(user / "training") in run.stderr


def test_the_wheel_ships_the_tuned_gains_and_the_cached_scores(installed):
    """``--policy tuned`` and the score against the best analytic baseline read data files of
    ``baselines``: they must be in the wheel, not only in the checkout."""
    python, _, user = installed
    code = (
        "from baselines.analytic import tuned_gains_path, load_tuned_gains; "
        "from baselines.references import ANALYTIC_SCORES_PATH; "
        "print(load_tuned_gains(tuned_gains_path('standard')).position[0], ANALYTIC_SCORES_PATH.is_file(), "
        "ANALYTIC_SCORES_PATH)"
    )
    out = _run([str(python), "-c", code], cwd=user.parent)
    assert out.returncode == 0, out.stderr
    first_gain, cached, path = out.stdout.split()
    assert float(first_gain) > 0 and cached == "True" and "site-packages" in path
