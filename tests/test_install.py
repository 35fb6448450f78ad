"""The README's two set-up commands, in order, in a fresh venv, then the CLI from another folder.

Then an uninstall, which must leave nothing of kinverse in site-packages.

The trap this guards against: numba used to write kernel caches into the installed package's
``__pycache__`` folders, pip did not remove them when ``pip install -e`` replaced the regular
install, and the left-over ``site-packages/kinverse`` then shadowed the editable install
(``kinverse robots`` failed in every folder but the checkout). kinverse/_numba_cache.py moves
those caches to a per-user folder.

To stay fast and offline the venv is made without pip and sees the running interpreter's
site-packages through a ``.pth`` line (numpy, numba, matplotlib, setuptools, pip are not
downloaded again); the ``.pth`` line does not run that site-packages' own ``.pth`` files, so
the shared editable install of kinverse stays invisible. kinverse itself is really built and
installed by pip, first as a wheel, then editable, from a copy of this checkout.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import pathlib
import shutil
import subprocess
import sys
import sysconfig
import tempfile

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent


def _run(command: list[str], cwd: pathlib.Path, env: dict[str, str], timeout: float = 900) -> str:
    done = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout,
                          check=False)
    assert done.returncode == 0, f"{' '.join(command)} failed in {cwd}:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done.stdout


@pytest.fixture
def install_folder():
    """A folder per user and checkout, kept between runs and locked while in use.

    The copy of the checkout always sits at the same path, so the per-user kernel cache
    (keyed by the source path) compiled by the first run serves the next ones: compiling every
    kernel from nothing takes minutes on a loaded machine, loading them a second.
    """
    digest = hashlib.sha1(str(ROOT).encode()).hexdigest()[:12]
    base = pathlib.Path(tempfile.gettempdir()) / f"kinverse-install-test-{os.getuid()}" / digest
    base.mkdir(parents=True, exist_ok=True)
    with open(base / "lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # one run at a time per checkout
        for name in ("src", "venv", "elsewhere"):
            shutil.rmtree(base / name, ignore_errors=True)
        yield base


@pytest.mark.skipif(not (ROOT / "pyproject.toml").is_file(), reason="needs the source checkout")
def test_readme_commands_in_order_leave_a_working_command(install_folder):
    tmp_path = install_folder
    source = tmp_path / "src"
    source.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", "build")
    shutil.copytree(ROOT / "kinverse", source / "kinverse", ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, source / name)

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=60)
    python = venv / "bin" / "python"
    site = pathlib.Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                       capture_output=True, text=True, check=True).stdout.strip())
    (site / "_outer_site.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    cache = tmp_path / "user-cache"  # kept between runs (see install_folder)
    env = {key: value for key, value in os.environ.items() if key not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}
    env.update(PATH=f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}", VIRTUAL_ENV=str(venv),
               KINVERSE_CACHE_DIR=str(cache), MPLBACKEND="Agg", PIP_NO_INDEX="1",
               PIP_DISABLE_PIP_VERSION_CHECK="1")
    pip = [str(python), "-m", "pip", "install", "--quiet", "--no-build-isolation"]
    kinverse = str(venv / "bin" / "kinverse")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()

    # 1. pip install '.[plot]' && kinverse paper  (small options: the same code paths, quickly)
    _run(pip + [".[plot]"], cwd=source, env=env)
    installed = site / "kinverse"
    assert (installed / "__init__.py").is_file()
    done = subprocess.run([kinverse, "paper", "--no-sweep", "--no-context", "--no-gain-bound", "--dt", "0.004",
                           "--speed", "0.4", "--out", str(elsewhere / "paper")], cwd=source, env=env,
                          capture_output=True, text=True, timeout=900, check=False)
    # 1 = a claim of the paper does not hold at these coarse settings; the command itself worked.
    assert done.returncode in (0, 1), done.stderr[-3000:]
    assert (elsewhere / "paper" / "summary.json").is_file()
    compiled = list(cache.rglob("*.nbi"))
    assert compiled, "the kernels were compiled and cached in the per-user folder"
    assert not list(installed.rglob("*.nb[ic]")), "no kernel cache inside the installed package"

    # 2. pip install -e '.[test]'  (the test extra's packages are the running interpreter's)
    _run(pip + ["-e", ".[test]"], cwd=source, env=env)
    assert not installed.exists(), f"the regular install left {sorted(p.name for p in installed.rglob('*'))[:5]}"

    # 3. the command from another folder, imported from the editable checkout
    out = _run([kinverse, "robots"], cwd=elsewhere, env=env)
    assert "panda" in out and "dexter" in out
    where = _run([str(python), "-c", "import kinverse; print(kinverse.__file__)"], cwd=elsewhere, env=env)
    assert pathlib.Path(where.strip()).resolve() == (source / "kinverse" / "__init__.py").resolve()
    out = _run([kinverse, "fk", "puma560", "0", "0.5", "-0.5", "0", "0.3", "0", "--json"], cwd=elsewhere, env=env)
    assert '"xyz"' in out

    # 4. uninstalling leaves a clean environment: nothing of kinverse in site-packages
    _run([str(python), "-m", "pip", "uninstall", "--yes", "--quiet", "kinverse"], cwd=elsewhere, env=env)
    assert not [p.name for p in site.iterdir() if "kinverse" in p.name.lower()]
    gone = subprocess.run([str(python), "-c", "import kinverse"], cwd=elsewhere, env=env, capture_output=True,
                          text=True, timeout=60, check=False)
    assert gone.returncode != 0 and "No module named 'kinverse'" in gone.stderr


def test_kernel_caches_live_outside_the_package_and_only_for_kinverse(tmp_path):
    import numba

    import kinverse
    from kinverse import _numba_cache
    from kinverse.model import _kernels

    package = pathlib.Path(kinverse.__file__).resolve().parent
    dispatchers = [f for f in vars(_kernels).values() if isinstance(f, numba.core.registry.CPUDispatcher)]
    assert dispatchers
    for function in dispatchers:
        path = pathlib.Path(function._cache._cache_path).resolve()
        assert not path.is_relative_to(package), path
        assert path.is_relative_to(_numba_cache.cache_root().resolve()), path
    # A function of another package keeps numba's own locator (beside its source here).
    module = tmp_path / "other_module.py"
    module.write_text("import numba\n@numba.njit(cache=True)\ndef f(x):\n    return x + 1\n")
    sys.path.insert(0, str(tmp_path))
    try:
        import other_module

        assert other_module.f(1) == 2
        assert pathlib.Path(other_module.f._cache._cache_path) == tmp_path / "__pycache__"
    finally:
        sys.path.remove(str(tmp_path))
        sys.modules.pop("other_module", None)
    _numba_cache.register()  # idempotent
    impl = getattr(numba.core.caching, "CacheImpl", None) or numba.core.caching._CacheImpl
    assert impl._locator_classes.count(_numba_cache.KinverseCacheLocator) == 1
