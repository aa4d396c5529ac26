"""The built wheel is complete: package data, license, version, and the CLI works from an installed wheel.

The wheel is built once per module from a copy of the checkout (so concurrent runs never share a
``build/`` folder or touch the checkout's ``*.egg-info``) with the running interpreter's setuptools, without
build isolation and without an index, so no network is needed.

- fast: the wheel's file list and metadata; ``default_path`` resolves inside a ``pip install --target`` of
  the wheel (an installation that is not the checkout);
- slow (``-m slow``, 1–2 min: an offline twin calibration): a fresh venv that sees the running
  interpreter's site-packages (torch, SB3, ... are not reinstalled) gets the wheel; ``sb3-twinning train``
  (default hyperparameter file) and ``sb3-twinning reproduce case1`` run from an empty working directory.
"""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import sysconfig
import venv
import zipfile
from collections.abc import Sequence
from email.parser import Parser
from importlib.metadata import version as installed_version
from pathlib import Path

import pytest
import yaml
from packaging.version import Version

import sb3_twinning

ROOT = Path(__file__).resolve().parents[1]
#: Files the wheel must contain (package data and the marker of PEP 561).
PACKAGE_DATA = (
    "sb3_twinning/hyperparams/__init__.py",
    "sb3_twinning/hyperparams/rtddpg.yml",
    "sb3_twinning/hyperparams/ddpg.yml",
    "sb3_twinning/hyperparams/rttd3.yml",
    "sb3_twinning/hyperparams/rtsac.yml",
    "sb3_twinning/py.typed",
)
#: Not copied to the build tree: VCS data, build products and run outputs.
IGNORED = (
    ".git",
    "build",
    "dist",
    "*.egg-info",
    "__pycache__",
    ".pytest_cache",
    ".ruff_cache",
    "runs",
    "out",
)
#: pyproject's license = "MIT" / license-files (PEP 639) need this setuptools.
MIN_SETUPTOOLS = Version("77")


def run(cmd: Sequence[str | os.PathLike[str]], cwd: Path, timeout: float = 600, **env: str) -> str:
    """Run ``cmd`` in ``cwd`` without ``PYTHONPATH`` (plus ``env``), fail the test on a non-zero exit.

    :param cmd: the command.
    :param cwd: working directory.
    :param timeout: seconds.
    :param env: extra environment variables.
    :return: the standard output.
    """
    environ = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    result = subprocess.run(
        [str(c) for c in cmd],
        cwd=cwd,
        env={**environ, **env},
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert result.returncode == 0, (
        f"{' '.join(map(str, cmd))} exited {result.returncode}\n"
        f"stdout:\n{result.stdout[-3000:]}\nstderr:\n{result.stderr[-3000:]}"
    )
    return result.stdout


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel built from a copy of the checkout."""
    setuptools_version = Version(installed_version("setuptools"))
    if setuptools_version < MIN_SETUPTOOLS:
        pytest.fail(
            f"building the wheel needs setuptools>={MIN_SETUPTOOLS} in the test environment (has "
            f"{setuptools_version}): pip install 'setuptools>={MIN_SETUPTOOLS}'"
        )
    base = tmp_path_factory.mktemp("wheel")
    source = base / "src"
    shutil.copytree(ROOT, source, symlinks=True, ignore=shutil.ignore_patterns(*IGNORED))
    out = base / "dist"
    run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            "-w",
            out,
            ".",
        ],
        cwd=source,
    )
    (path,) = out.glob("sb3_twinning-*.whl")
    return path


def test_wheel_ships_package_data_and_metadata(wheel: Path) -> None:
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
        (metadata_name,) = (n for n in names if n.endswith(".dist-info/METADATA"))
        metadata = Parser().parsestr(archive.read(metadata_name).decode())
        shipped_rtddpg = archive.read("sb3_twinning/hyperparams/rtddpg.yml").decode()
    dist_info = metadata_name.split("/")[0]
    assert set(PACKAGE_DATA) <= names, sorted(set(PACKAGE_DATA) - names)
    assert f"{dist_info}/licenses/LICENSE" in names
    assert {n.split("/")[0] for n in names} == {"sb3_twinning", dist_info}  # no hyperparams/, tests/, ...
    assert metadata["Version"] == sb3_twinning.__version__ == "0.2.0.dev0"
    assert metadata["License-Expression"] == "MIT"
    assert shipped_rtddpg == (ROOT / "sb3_twinning" / "hyperparams" / "rtddpg.yml").read_text()


def test_default_path_resolves_in_the_installed_wheel(wheel: Path, tmp_path: Path) -> None:
    target, work = tmp_path / "site", tmp_path / "work"
    work.mkdir()
    run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "--target", target, wheel],
        cwd=work,
    )
    probe = (
        "import json, sb3_twinning\n"
        "from sb3_twinning.hyperparams import default_path, shipped_files\n"
        "print(json.dumps({'package': sb3_twinning.__file__,\n"
        "                  'files': {a: str(default_path(a)) for a in shipped_files()}}))\n"
    )
    found = json.loads(run([sys.executable, "-c", probe], cwd=work, PYTHONPATH=str(target)).splitlines()[-1])
    assert Path(found["package"]).resolve().is_relative_to(target.resolve())  # the wheel, not the checkout
    assert set(found["files"]) == {
        "rtddpg",
        "rttd3",
        "rtsac",
        "ddpg",
        "ddpg_bootstrap",
        "ddpg_tuned",
        "rtddpg_tuned",
    }
    for algo, path in found["files"].items():
        path = Path(path)
        assert path.resolve() == (target / "sb3_twinning" / "hyperparams" / f"{algo}.yml").resolve()
        assert "FWMAV-v0" in yaml.safe_load(path.read_text())


def test_default_path_of_the_checkout() -> None:
    from sb3_twinning.algorithms import ALGORITHMS
    from sb3_twinning.hyperparams import default_path, shipped_files

    assert shipped_files() == (
        "ddpg",
        "ddpg_bootstrap",
        "ddpg_tuned",
        "rtddpg",
        "rtddpg_tuned",
        "rtsac",
        "rttd3",
    )
    assert {a.hyperparams for a in ALGORITHMS.values()} - {None} <= set(shipped_files())
    for algo in shipped_files():
        assert (
            default_path(algo).resolve() == (ROOT / "sb3_twinning" / "hyperparams" / f"{algo}.yml").resolve()
        )
    # the top-level hyperparams/ of a checkout is the same folder (the README's -conf hyperparams/...)
    assert (ROOT / "hyperparams").resolve() == (ROOT / "sb3_twinning" / "hyperparams").resolve()
    with pytest.raises(
        ValueError, match=r"no shipped hyperparameter file 'td3'; shipped: ddpg, ddpg_bootstrap"
    ):
        default_path("td3")


def _outer_site_packages() -> list[str]:
    """The running interpreter's site-packages folders (those of its venv when it runs in one)."""
    paths = [*site.getsitepackages(), sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]]
    if site.ENABLE_USER_SITE:
        paths.append(site.getusersitepackages())
    return [p for p in dict.fromkeys(paths) if Path(p).is_dir()]


@pytest.mark.slow
def test_cli_runs_from_a_wheel_installed_outside_the_checkout(wheel: Path, tmp_path: Path) -> None:
    env_dir, work = tmp_path / "venv", tmp_path / "work"
    work.mkdir()
    # the base interpreter, with its site-packages, plus (.pth) the running one's: nothing is reinstalled
    venv.EnvBuilder(system_site_packages=True, with_pip=False, symlinks=os.name != "nt").create(env_dir)
    bindir = "Scripts" if os.name == "nt" else "bin"
    python = env_dir / bindir / ("python.exe" if os.name == "nt" else "python")
    paths = json.loads(
        run([python, "-c", "import json, sysconfig; print(json.dumps(sysconfig.get_paths()))"], cwd=work)
    )
    purelib, scripts = Path(paths["purelib"]), Path(paths["scripts"])
    (purelib / "_outer_site_packages.pth").write_text("\n".join(_outer_site_packages()) + "\n")
    run([python, "-c", "import torch, stable_baselines3, gymnasium, yaml"], cwd=work)

    # --force-reinstall: an (editable) install of the same version in the outer site-packages would make pip
    # skip the wheel; pip never uninstalls it, it is "outside environment".
    install = ["install", "--force-reinstall", "--no-deps", "--no-build-isolation", "--no-index", wheel]
    run([python, "-m", "pip", *install], cwd=work)
    probe = "import sb3_twinning; print(sb3_twinning.__file__); print(sb3_twinning.__version__)"
    package, version = run([python, "-c", probe], cwd=work).splitlines()[-2:]
    assert Path(package).resolve().is_relative_to(purelib.resolve()), package  # not the checkout's
    assert version == sb3_twinning.__version__

    cli = scripts / ("sb3-twinning.exe" if os.name == "nt" else "sb3-twinning")
    # a cold disk cache (generated kernels, offline twin) of its own: the user's is neither used nor written
    path = {
        "PATH": f"{scripts}{os.pathsep}{os.environ.get('PATH', '')}",
        "SB3_TWINNING_CACHE_DIR": str(tmp_path / "cache"),
    }
    run([cli, "train", "--episodes", "6", "--save", "model"], cwd=work, timeout=900, **path)
    assert (work / "model.zip").is_file()
    run(
        [cli, "reproduce", "case1", "--seeds", "1", "--episodes", "6", "--out", "out", "--workers", "1"],
        cwd=work,
        timeout=900,
        **path,
    )
    assert (work / "out" / "report.md").is_file()
