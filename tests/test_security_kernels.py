"""The kernel cache runs no other user's code (issue 19, item 1; docs/security.md): a module, bytecode or
numba cache file planted by another user (``nobody``, uid 65534) is refused or never looked at; a folder or
file of yours that others can write (an earlier version's cache, umask 002) is tightened (go-w) and used;
and the fallback when the configured folder cannot be used is a private folder.

The tests that plant another user's file do it with ``os.chown(path, NOBODY, NOBODY)``, so they need root
(the CI runs as root); as another user they are skipped."""

from __future__ import annotations

import importlib.util
import os
import pickle
import py_compile
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from sb3_twinning.twins import codegen

NOBODY = 65534
pytestmark = pytest.mark.skipif(os.name != "posix", reason="owners and modes are POSIX")
needs_root = pytest.mark.skipif(
    os.name != "posix" or os.geteuid() != 0, reason="planting another user's file needs root"
)
SOURCE = "import numba\n\n\n@numba.njit(cache=True)\ndef f(x):\n    return x + 1\n"


def planted(marker: Path) -> str:
    """Module source that leaves ``marker`` behind when it runs."""
    return f"open({str(marker)!r}, 'w').close()\n"


def give_away(path: Path, mode: int | None = None) -> Path:
    os.chown(path, NOBODY, NOBODY)
    if mode is not None:
        os.chmod(path, mode)
    return path


@pytest.fixture
def names():
    """Fresh module names; their ``sys.modules`` entries are removed afterwards."""
    used: list[str] = []

    def name(tag: str) -> str:
        used.append(f"sb3_twinning_kernels_security_{tag}")
        return used[-1]

    yield name
    for module in used:
        sys.modules.pop(module, None)


@pytest.fixture
def cache(tmp_path, monkeypatch) -> Path:
    """A configured cache; returns its (not yet created) kernels folder."""
    monkeypatch.setenv("SB3_TWINNING_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache" / "kernels"


@pytest.fixture
def temp(tmp_path, monkeypatch) -> Path:
    """A configured cache that cannot be created (its parent is a file) and a fresh temporary directory."""
    (tmp_path / "a-file").write_text("")
    monkeypatch.setenv("SB3_TWINNING_CACHE_DIR", str(tmp_path / "a-file" / "cache"))
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setenv("TMPDIR", str(folder))
    monkeypatch.setattr(tempfile, "tempdir", None)
    return folder


@needs_root
def test_a_kernel_planted_in_the_temporary_directory_never_runs(tmp_path, temp, cache):
    """The tester's case, end to end in a new process: the configured cache cannot be used, and another user
    planted the box twin's kernel module in ``$TMPDIR/sb3_twinning/kernels`` (where the cache used to fall
    back) and in ``$TMPDIR/sb3_twinning-0``; building the twin runs neither and says where its kernels are."""
    from test_generic_kernels import spaces_of

    from sb3_twinning.twins.box import box_twin

    name = box_twin(*spaces_of(3, 1), dt=0.05)._kernels.__name__
    marker = tmp_path / "PWNED"
    for folder in (temp / "sb3_twinning", temp / f"sb3_twinning-{os.geteuid()}"):
        (folder / "kernels").mkdir(parents=True)
        (folder / "kernels" / f"{name}.py").write_text(planted(marker))
        for path in (folder, folder / "kernels", folder / "kernels" / f"{name}.py"):
            give_away(path, 0o777)
    env = {**os.environ, "SB3_TWINNING_CACHE_DIR": str(tmp_path / "a-file" / "cache"), "TMPDIR": str(temp)}
    probe = (
        f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "from sb3_twinning.twins.box import box_twin\nfrom test_generic_kernels import spaces_of\n"
        "print(box_twin(*spaces_of(3, 1), dt=0.05)._kernels.__file__)\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, timeout=300)
    assert not marker.exists(), "a planted kernel ran"
    assert out.returncode == 0, out.stderr[-2000:]
    assert "private temporary folder" in out.stderr and "SB3_TWINNING_CACHE_DIR" in out.stderr
    used = Path(out.stdout.strip().splitlines()[-1])
    assert used.parent.parent.parent == temp and used.parent.parent.name.startswith("sb3_twinning-")
    assert used.parent.parent != temp / f"sb3_twinning-{os.geteuid()}"  # taken by nobody: a mkdtemp folder
    assert (used.parent.parent.stat().st_mode & 0o777, used.parent.parent.stat().st_uid) == (
        0o700,
        os.geteuid(),
    )


def test_the_fallback_is_private_and_warned_about_once(temp):
    with pytest.warns(UserWarning, match="private temporary folder") as warned:
        kernels, offline = codegen.cache_dir(), codegen.cache_dir("offline")
    assert len(warned) == 1 and "SB3_TWINNING_CACHE_DIR" in str(warned[0].message)
    private = temp / f"sb3_twinning-{os.geteuid()}"
    assert (kernels, offline) == (private / "kernels", private / "offline")
    for folder in (private, kernels, offline):
        assert (folder.stat().st_mode & 0o777, folder.stat().st_uid) == (0o700, os.geteuid())


@needs_root
@pytest.mark.parametrize("taken_by", ["folder", "file", "link"])
def test_a_fallback_name_taken_by_another_user_is_not_used(tmp_path, temp, names, taken_by):
    """Another user made ``$TMPDIR/sb3_twinning-<uid>`` first: a folder of theirs, a file, or a link to a
    folder of theirs; the kernels go to a new private folder, nothing is written to theirs."""
    taken, theirs = temp / f"sb3_twinning-{os.geteuid()}", tmp_path / "theirs"
    theirs.mkdir()
    give_away(theirs, 0o777)
    {"folder": taken.mkdir, "file": taken.touch, "link": lambda: taken.symlink_to(theirs)}[taken_by]()
    if taken_by != "link":
        give_away(taken, 0o777)
    with pytest.warns(UserWarning, match="private temporary folder"):
        module = codegen._import(names(f"fallback_{taken_by}"), SOURCE)
    folder = Path(module.__file__).parent.parent
    assert folder.parent == temp and folder != taken and folder.name.startswith("sb3_twinning-")
    assert folder.stat().st_mode & 0o777 == 0o700 and folder.stat().st_uid == os.geteuid()
    assert list(theirs.iterdir()) == [] and (not taken.is_dir() or list(taken.iterdir()) == [])


@needs_root
def test_the_offline_weights_use_the_same_folder_logic(temp):
    from sb3_twinning.envs.fwmav.config import FWMAVConfig
    from sb3_twinning.envs.fwmav.default_twin import offline_cache_path

    with pytest.warns(UserWarning, match="private temporary folder"):
        path = offline_cache_path(FWMAVConfig())
    assert path.parent == temp / f"sb3_twinning-{os.geteuid()}" / "offline"
    give_away(path.parent)
    with pytest.raises(PermissionError, match="offline.* is owned by uid 65534"):
        offline_cache_path(FWMAVConfig())


@needs_root
@pytest.mark.parametrize("level", ["kernels", "root"])
@pytest.mark.parametrize("mode", [0o755, 0o777], ids=["0o755", "0o777"])
def test_a_cache_folder_of_another_user_is_refused(tmp_path, cache, names, level, mode):
    """The kernels folder or the package's root folder (``$SB3_TWINNING_CACHE_DIR``) of another user."""
    name, marker = names("folder"), tmp_path / "PWNED"
    cache.mkdir(parents=True)
    (cache / f"{name}.py").write_text(planted(marker))
    folder = cache if level == "kernels" else cache.parent
    give_away(folder, mode)
    with pytest.raises(
        PermissionError, match=f"{re.escape(str(folder))} is owned by uid 65534.*SB3_TWINNING_CACHE_DIR"
    ):
        codegen._import(name, SOURCE)
    assert not marker.exists()
    assert folder.stat().st_mode & 0o777 == mode  # another user's folder is not changed


def test_a_cache_folder_of_yours_others_can_write_is_tightened(cache, names):
    """Earlier versions made the cache with a plain mkdir (0o775 under umask 002): chmod go-w, then used."""
    cache.mkdir(parents=True)
    os.chmod(cache.parent, 0o775)
    os.chmod(cache, 0o777)
    assert codegen._import(names("tightened"), SOURCE).f(1) == 2
    assert (cache.parent.stat().st_mode & 0o777, cache.stat().st_mode & 0o777) == (0o755, 0o755)


def test_an_entry_that_cannot_be_tightened_is_refused(cache, names, monkeypatch):
    cache.mkdir(parents=True)
    os.chmod(cache, 0o777)

    def read_only(path, mode, **kwargs):
        raise PermissionError(30, "Read-only file system")

    monkeypatch.setattr(codegen.os, "chmod", read_only)
    problem = (
        "is writable by the group and others (mode 0o777) and cannot be tightened (chmod go-w: Read-only"
    )
    with pytest.raises(PermissionError, match=f"{re.escape(f'{cache} {problem}')}.*SB3_TWINNING_CACHE_DIR"):
        codegen._import(names("read_only"), SOURCE)


@needs_root
def test_a_module_file_of_another_user_is_refused(tmp_path, cache, names):
    name, marker = names("module"), tmp_path / "PWNED"
    cache.mkdir(parents=True, mode=0o700)
    (cache / f"{name}.py").write_text(planted(marker))
    give_away(cache / f"{name}.py", 0o644)
    with pytest.raises(PermissionError, match=f"{name}.py is owned by uid 65534"):
        codegen._import(name, SOURCE)
    assert not marker.exists()


def _plant_bytecode(module: Path, marker: Path) -> Path:
    """Bytecode of ``planted(marker)`` that Python loads for ``module`` without looking at its source."""
    fake = module.with_name("fake.py")
    fake.write_text(planted(marker))
    pyc = Path(importlib.util.cache_from_source(str(module)))
    py_compile.compile(
        str(fake),
        cfile=str(pyc),
        doraise=True,
        invalidation_mode=py_compile.PycInvalidationMode.UNCHECKED_HASH,
    )
    fake.unlink()
    return give_away(pyc, 0o644)


@needs_root
def test_planted_bytecode_is_refused(tmp_path, cache, names):
    name, marker = names("bytecode"), tmp_path / "PWNED"
    module = codegen._import(name, SOURCE)
    pyc = _plant_bytecode(Path(module.__file__), marker)
    del sys.modules[name]
    with pytest.raises(PermissionError, match=f"{pyc.name} is owned by uid 65534"):
        codegen._import(name, SOURCE)
    assert not marker.exists()


@needs_root
def test_a_planted_numba_index_is_refused(tmp_path, cache, names):
    """numba's index file is a pickle it loads on the first call of a cached function."""
    import numba

    class Plant:
        def __reduce__(self):
            return os.system, (f"touch {marker}",)

    name, marker = names("numba"), tmp_path / "PWNED"
    path = Path(codegen._import(name, SOURCE).__file__)
    del sys.modules[name]
    index = path.parent / "__pycache__" / f"{name}.f-4.py{sys.version_info[0]}{sys.version_info[1]}.nbi"
    index.write_bytes(pickle.dumps(numba.__version__) + pickle.dumps(Plant()))
    give_away(index, 0o644)
    with pytest.raises(PermissionError, match=f"{index.name} is owned by uid 65534"):
        codegen._import(name, SOURCE).f(1)
    assert not marker.exists()


@needs_root
def test_a_pycache_folder_of_another_user_is_refused(cache, names):
    name = names("pycache")
    (cache / "__pycache__").mkdir(parents=True)
    give_away(cache / "__pycache__", 0o755)
    with pytest.raises(PermissionError, match="__pycache__ is owned by uid 65534"):
        codegen._import(name, SOURCE)


def test_group_writable_files_count_only_where_the_group_can_reach_them(tmp_path):
    """numba writes its files with the umask's mode (0o664 under umask 002): harmless in a 0o700 folder,
    tightened (0o644) where the group can reach them."""
    folder = tmp_path / "folder"
    folder.mkdir(mode=0o700)
    file = folder / "m.nbi"
    file.write_text("")
    os.chmod(file, 0o664)
    codegen.check_trusted(folder, [file])
    assert file.stat().st_mode & 0o777 == 0o664
    os.chmod(folder, 0o750)  # the group can reach it, others cannot: only g+w goes
    os.chmod(file, 0o666)
    codegen.check_trusted(folder, [file])
    assert (folder.stat().st_mode & 0o777, file.stat().st_mode & 0o777) == (0o750, 0o646)
    file.unlink()
    file.symlink_to(tmp_path)
    with pytest.raises(PermissionError, match="m.nbi is not a regular file"):
        codegen.check_trusted(folder, [file])


@needs_root
def test_a_group_writable_file_of_another_user_is_refused(tmp_path):
    folder = tmp_path / "folder"
    folder.mkdir(mode=0o755)
    file = folder / "m.nbi"
    file.touch()
    give_away(file, 0o664)
    with pytest.raises(PermissionError, match=r"m.nbi is owned by uid 65534"):
        codegen.check_trusted(folder, [file])
    assert file.stat().st_mode & 0o777 == 0o664


@pytest.mark.parametrize(
    "owner", [pytest.param(NOBODY, marks=needs_root, id="theirs"), pytest.param(None, id="yours")]
)
def test_numbas_own_cache_folder_is_checked_when_configured(tmp_path, cache, names, monkeypatch, owner):
    """``NUMBA_CACHE_DIR``: another user's folder is refused; yours, 0o777, is tightened and used."""
    from numba.core import config

    shared = tmp_path / "numba-cache"
    shared.mkdir()
    os.chmod(shared, 0o777)
    if owner is not None:
        os.chown(shared, owner, owner)
    monkeypatch.setattr(config, "CACHE_DIR", str(shared))
    if owner is not None:
        with pytest.raises(PermissionError, match="numba-cache is owned by uid 65534"):
            codegen._import(names("numba_dir"), SOURCE)
        return
    assert codegen._import(names("numba_dir"), SOURCE).f(1) == 2
    assert shared.stat().st_mode & 0o777 == 0o755


#: A cache as earlier versions left it, in a new process under umask 002: the folders made with a plain
#: ``mkdir(parents=True)`` (0o775), the module 0o664, imported and called once without checks, so Python and
#: numba add their ``__pycache__`` (or ``NUMBA_CACHE_DIR/kernels_<sha1>``) folders and files with that mode.
OLD_CACHE = """import importlib.util, os, sys
from pathlib import Path
os.umask(0o002)
name, kernels = sys.argv[1], Path(sys.argv[2]) / "kernels"
kernels.mkdir(parents=True)
(kernels / f"{name}.py").write_text(sys.argv[3])
spec = importlib.util.spec_from_file_location(name, kernels / f"{name}.py")
module = sys.modules[name] = importlib.util.module_from_spec(spec)
spec.loader.exec_module(module)
print(module.f(1))
"""
#: This version, in a new process under umask 002: build (import) the module through the checks.
NEW_PROCESS = """import os, sys
os.umask(0o002)
from sb3_twinning.twins import codegen
print(codegen._import(sys.argv[1], sys.argv[3]).f(1))
"""


@pytest.mark.parametrize("numba_cache_dir", [False, True], ids=["pycache", "NUMBA_CACHE_DIR"])
def test_a_cache_made_by_an_earlier_version_under_umask_002_is_tightened_and_used(tmp_path, numba_cache_dir):
    """Ubuntu's umask 002: the old cache's folders are 0o775 and its files 0o664 (and numba makes its folders
    of ``NUMBA_CACHE_DIR`` so in every process). Every later process tightens them (go-w) and uses them."""
    root, name = tmp_path / "cache", "sb3_twinning_kernels_security_umask"
    env = {**os.environ, "SB3_TWINNING_CACHE_DIR": str(root)}
    for variable in (
        "PYTHONPYCACHEPREFIX",
        "PYTHONDONTWRITEBYTECODE",
    ):  # Python writes its bytecode, as usual
        env.pop(variable, None)
    if numba_cache_dir:
        env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba")
    else:
        env.pop("NUMBA_CACHE_DIR", None)
    for probe in (OLD_CACHE, NEW_PROCESS, NEW_PROCESS):
        out = subprocess.run(
            [sys.executable, "-c", probe, name, str(root), SOURCE],
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert out.returncode == 0, out.stderr[-2000:]
        assert out.stdout.strip().splitlines()[-1] == "2"
        if probe is OLD_CACHE:  # the old layout, as the reviewer found it
            assert (root / "kernels").stat().st_mode & 0o777 == 0o775
            assert (root / "kernels" / f"{name}.py").stat().st_mode & 0o777 == 0o664
    folders = [root, root / "kernels", root / "kernels" / "__pycache__"]
    if numba_cache_dir:
        folders += [tmp_path / "numba", *(tmp_path / "numba").glob("kernels_*")]
    assert len(folders) == (5 if numba_cache_dir else 3)
    for folder in folders:
        assert folder.stat().st_mode & 0o777 == 0o755, folder
        for file in folder.iterdir():
            assert file.is_dir() or not file.stat().st_mode & 0o022, file
    cached = {f.suffix for folder in folders for f in folder.glob(f"{name}.*")}
    assert {".pyc", ".nbi", ".nbc"} <= cached, cached  # bytecode and numba's index and data were checked


def test_every_missing_level_is_made_private_and_the_root_is_checked(tmp_path, monkeypatch):
    """``mkdir(parents=True, mode=0o700)`` gave the levels above the last the umask's mode (0o775 under
    umask 002): each missing level is made 0o700; an existing root of yours others can write is tightened."""
    root = tmp_path / "a" / "b" / "cache"
    monkeypatch.setenv("SB3_TWINNING_CACHE_DIR", str(root))
    old = os.umask(0o002)
    try:
        kernels = codegen.cache_dir()
    finally:
        os.umask(old)
    assert kernels == root / "kernels"
    for folder in (tmp_path / "a", tmp_path / "a" / "b", root, kernels):
        assert folder.stat().st_mode & 0o777 == 0o700, folder
    os.chmod(root, 0o777)
    codegen.cache_dir("offline")
    assert root.stat().st_mode & 0o777 == 0o755
