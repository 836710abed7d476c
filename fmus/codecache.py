"""Where an FMU runs its bundled flexrobot code from: a per-user copy keyed by its content.

A host extracts an FMU into a new temporary folder in every process (fmpy: ``/tmp/tmpXXXX/``),
and numba keys its on-disk cache of compiled kernels on the source files' paths and modification
times. Imported from there, the bundled code compiled every kernel again in every process
(10-40 s before the first step). So the FMU's entry script calls :func:`use_cached_copy` before
it imports flexrobot: the bundled packages are copied, once per user and content, to
``<cache>/code-<hash>/flexrobot/``, and imported from there, where numba's cache
(``__pycache__`` beside each source file) persists from one process to the next, whatever
folder the host unpacked the FMU into.

``<cache>`` is ``$FLEXROBOT_CACHE_DIR``, else the platform's user cache folder for flexrobot
(platformdirs: ``~/.cache/flexrobot`` on Linux). A copy is written into a temporary folder beside
its place and renamed into it, so processes that start at once see either no copy or a complete
one, and the first rename wins. Nothing is written outside ``<cache>``; copies not used for 30
days are removed when a new one is made, and any of them may be deleted at any time. Where
``<cache>`` cannot be written, the FMU runs the code where the host unpacked it (and says so in
a warning).

The entry script loads this file by its path, before flexrobot is importable: standard library
only (and platformdirs).
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

ENV = "FLEXROBOT_CACHE_DIR"
#: the file in an FMU's resources that lists the Python packages its code imports
REQUIREMENTS = "requirements.txt"
#: the folder in an FMU's resources with the compiled kernels it ships: <package folder>/<file>
#: for that folder's __pycache__ (flexrobot.cosim.build.compile_kernels)
KERNELS = "flexrobot-kernels"
#: the flexrobot packages an FMU bundles (byte-identical in the FMUs of one build)
PACKAGES = ("contract", "plant", "controllers", "fmus")
_UNUSED = 30 * 86400  # s: a copy not used for that long is removed when a new one is made
_USED = ".used"  # touched at every start: the copy's last use


def cache_root() -> Path:
    """``$FLEXROBOT_CACHE_DIR``, else the platform's user cache folder for flexrobot."""
    chosen = os.environ.get(ENV)
    if chosen:
        return Path(chosen).expanduser()
    from platformdirs import user_cache_path

    return user_cache_path("flexrobot", appauthor=False)


def cached_copy(resources: Path, code_hash: str) -> Path:
    """The folder holding ``flexrobot/``: a copy of ``resources/flexrobot`` with the kernels
    the FMU ships in numba's cache folders (made now if missing)."""
    root = cache_root()
    folder = root / f"code-{code_hash[:16]}"
    if not (folder / "flexrobot").is_dir():
        root.mkdir(parents=True, exist_ok=True)
        incoming = Path(tempfile.mkdtemp(prefix=".incoming-", dir=root))
        try:
            shutil.copytree(resources / "flexrobot", incoming / "flexrobot", ignore=shutil.ignore_patterns("*.pyc"))
            for file in (resources / KERNELS).rglob("*.nb[ic]"):
                under = file.parent.relative_to(resources / KERNELS)
                (incoming / "flexrobot" / under / "__pycache__").mkdir(exist_ok=True)
                shutil.copyfile(file, incoming / "flexrobot" / under / "__pycache__" / file.name)
            try:
                os.rename(incoming, folder)
            except OSError:  # another process renamed its copy first
                if not (folder / "flexrobot").is_dir():
                    raise
        finally:
            shutil.rmtree(incoming, ignore_errors=True)
        _prune(root, folder)
    (folder / _USED).touch()
    return folder


def _prune(root: Path, keep: Path) -> None:
    """Remove the copies not used for _UNUSED seconds (a copy in use is touched at its start),
    and what a process that died while copying left (a day old)."""
    now = time.time()
    for old in (*root.glob("code-*"), *root.glob(".incoming-*")):
        try:
            stamp = (old / _USED).stat().st_mtime if old.name.startswith("code-") else old.stat().st_mtime
        except OSError:
            continue
        if old != keep and now - stamp > (_UNUSED if old.name.startswith("code-") else 86400):
            shutil.rmtree(old, ignore_errors=True)


def use_cached_copy(resources: Path, code_hash: str) -> tuple[Path | None, str | None]:
    """Put the per-user copy of the code bundled in ``resources/flexrobot`` first on sys.path.

    Returns (that folder, or None if the process has imported all of flexrobot's packages
    already; a warning, or None). What the process has imported already stays: the adapter then
    checks that the code imported is the bundled code (by its hash)."""
    if all(f"flexrobot.{name}" in sys.modules for name in PACKAGES):
        return None, None
    try:
        folder = cached_copy(Path(resources), code_hash)
    except (OSError, ImportError) as exc:
        return Path(resources), (
            f"no per-user copy of the FMU's code ({type(exc).__name__}: {exc}): its kernels are compiled "
            f"again in every process; set {ENV} to a folder this user can write")
    if str(folder) not in sys.path:
        sys.path.insert(0, str(folder))
    return folder, None


def requirements(resources: Path) -> list[str]:
    """The requirement lines of ``resources/requirements.txt`` (without comments)."""
    try:
        text = (Path(resources) / REQUIREMENTS).read_text()
    except OSError:
        return []
    lines = (line.split("#", 1)[0].strip() for line in text.splitlines())
    return [line for line in lines if line]


def missing_module(exc: ImportError, resources: Path) -> str:
    """What a failed import of the FMU's code says: the module, the Python, what to install."""
    needed = requirements(resources) or ["numpy", "scipy", "numba", "platformdirs"]
    quoted = " ".join(f"'{r}'" for r in needed)  # no double quote: pythonfmu logs the repr
    return (f"{exc} in {sys.executable}, the Python that runs this FMU: it needs {', '.join(needed)} "
            f"(resources/{REQUIREMENTS} in the FMU); install them with: {sys.executable} -m pip install {quoted}")
