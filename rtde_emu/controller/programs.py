"""The programs folder behind dashboard ``load``: name resolution and the loaded program.

Theory of operation
-------------------
PolyScope loads ``.urp`` programs from its programs folder (``/ursim/programs`` on URSim,
``/programs`` on a robot). ``load NAME`` resolves NAME inside the folder given with
``--programs DIR``:

* a relative name is relative to the folder (sub-folders included: ``cell/pick.urp``);
* an absolute name must lie inside the folder, or start with the robot's own folder
  (``/ursim/programs/`` or ``/programs/``), which stands for DIR (``/ursim/programs/cell/pick.urp``
  is ``DIR/cell/pick.urp``); any other absolute name is looked up by its file name in DIR;
* nothing outside the folder is ever read: ``..`` and symbolic links that lead out of it are
  refused like a missing file.

A ``.urp`` file (gzip or plain ``URProgram`` XML) is translated to URScript by
:mod:`rtde_emu.script.urp`; when no ``NAME.urp`` exists, ``NAME.script`` of the same stem runs
instead (a program written directly in URScript). Any other name is read as URScript.

Programs are translated and compiled when they are loaded, so ``load`` reports a broken program
at once (``Error while loading program: NAME: reason``, the reason naming the node and its line
and column) and ``play`` only starts an already compiled program. The exception is a program
with an External Control node: the driver's script is fetched when the program is played (as the
URCap does), then spliced in and compiled by :meth:`ProgramStore.complete`. All of this happens in
the caller's thread, never in the tick.
"""

from __future__ import annotations

import functools
import posixpath
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from rtde_emu.controller.program_cache import cached_compile
from rtde_emu.script import Program, ScriptSyntaxError, compile_script
from rtde_emu.script.urp import (
    MAX_URP_BYTES,
    UrpError,
    UrpProgram,
    splice_external_control,
    translate,
)
from rtde_emu.versions import Version

ROBOT_FOLDERS = ("/ursim/programs", "/programs")
"""Absolute folders that clients written for URSim or a robot use for the programs folder."""


class ProgramNotFound(Exception):
    """No such program in the programs folder (or no folder)."""


class ProgramInvalid(Exception):
    """The program file exists but does not translate or compile."""


@dataclass(frozen=True, slots=True, kw_only=True)
class LoadedProgram:
    """A program loaded through the dashboard.

    ``name`` is what the client asked for (reported back by ``programState``: file name only;
    ``get loaded program``: the full path), ``file`` the file that was read. ``program`` is the
    compiled program, or None while it waits for the External Control script (``urp`` then
    holds the translation to complete with :meth:`ProgramStore.complete`).
    """

    name: str
    path: str
    file: Path
    program: Program | None
    urp: UrpProgram | None = None

    @property
    def file_name(self) -> str:
        return posixpath.basename(self.name.rstrip("/"))

    @property
    def needs_external_control(self) -> bool:
        return self.program is None and self.urp is not None and self.urp.external_control


@dataclass(frozen=True, slots=True)
class ProgramStore:
    """Resolves, translates and compiles programs from one folder (``None``: nothing loads)."""

    folder: Path | None

    def resolve(self, name: str) -> Path:
        """The file for ``name``: the ``.urp`` itself, else the ``.script`` of its stem.

        Raises:
            ProgramNotFound: no folder, a name outside it, or no such file.
        """
        try:
            return self._inside(name, want_dir=False)
        except ProgramNotFound:
            if PurePosixPath(name.strip()).suffix.lower() != ".urp":
                raise
        return self._inside(str(PurePosixPath(name.strip()).with_suffix(".script")), want_dir=False)

    def resolve_file(self, name: str) -> Path:
        """Any file in the folder by the same rules (dashboard ``load installation``). Raises
        ProgramNotFound."""
        return self._inside(name, want_dir=False)

    def resolve_dir(self, name: str) -> Path:
        """A directory inside the folder (dashboard ``generate support file``). Raises
        ProgramNotFound."""
        return self._inside(name, want_dir=True)

    def _inside(self, name: str, *, want_dir: bool) -> Path:
        if self.folder is None or not name.strip() or "\x00" in name:
            raise ProgramNotFound(name)
        root = self.folder.resolve()
        given = PurePosixPath(name.strip())
        candidates: list[Path] = []
        if not given.is_absolute():
            candidates.append(root / given)
        else:
            candidates.append(Path(given))
            for robot in ROBOT_FOLDERS:
                if given.is_relative_to(robot):
                    candidates.append(root / given.relative_to(robot))
            candidates.append(root / given.name)
        for cand in candidates:
            path = cand.resolve()
            if path.is_relative_to(root) and (path.is_dir() if want_dir else path.is_file()):
                return path
        raise ProgramNotFound(name)

    def _read_script_file(self, name: str) -> str:
        """A ``Script type="File"`` node's file, by the same rules as program names."""
        try:
            path = self._inside(name, want_dir=False)
        except ProgramNotFound:
            raise FileNotFoundError(f"no such file in the programs folder: {name}") from None
        return _read(path).decode("utf-8")

    def load(self, name: str, version: Version | None = None) -> LoadedProgram:
        """Resolve, translate and compile ``name`` for software ``version``.

        Raises:
            ProgramNotFound: see :meth:`resolve`.
            ProgramInvalid: the file does not translate (``.urp``) or compile; the message
                says why (for a ``.urp``: which node, at which line and column).
        """
        file = self.resolve(name)
        shown = name.strip()
        assert self.folder is not None
        path = shown if shown.startswith("/") else str(self.folder.resolve() / shown)
        try:
            data = _read(file)
            if file.suffix.lower() == ".urp":
                urp = translate(data, read_script=self._read_script_file)
                if urp.external_control:
                    return LoadedProgram(name=shown, path=path, file=file, program=None, urp=urp)
                program = _compile(urp.script, version)
                return LoadedProgram(name=shown, path=path, file=file, program=program, urp=urp)
            program = _compile(data.decode("utf-8"), version)
        except (OSError, UnicodeDecodeError, ScriptSyntaxError, UrpError) as exc:
            raise ProgramInvalid(_reason(exc)) from exc
        return LoadedProgram(name=shown, path=path, file=file, program=program)

    @staticmethod
    def complete(loaded: LoadedProgram, received: str, version: Version | None = None) -> Program:
        """Splice the External Control script ``received`` into ``loaded`` and compile it.

        Raises:
            ProgramInvalid: the result does not compile.
        """
        assert loaded.urp is not None
        try:
            return _compile(splice_external_control(loaded.urp, received), version)
        except ScriptSyntaxError as exc:
            raise ProgramInvalid(_reason(exc)) from exc


def _read(path: Path) -> bytes:
    if path.stat().st_size > MAX_URP_BYTES:
        raise OSError(f"{path.name} is larger than {MAX_URP_BYTES} bytes")
    return path.read_bytes()


@functools.lru_cache(maxsize=16)
def compile_cached(text: str, version: Version | None = None) -> Program:
    """:func:`compile_script`, remembering the last programs compiled.

    Drivers send the same large program again and again (UR's client library resends its
    1,250-line control script every time it reconnects, and the External Control node fetches
    it on every play); compiling it takes longer than such a client waits for it to start
    (500 ms) on a loaded machine. Programs are immutable, so a compiled one can run again;
    a large one is also kept on disk for the next emulator process (program_cache.py).
    """
    return cached_compile(text, version, compile_script)


def _compile(text: str, version: Version | None) -> Program:
    return compile_cached(text if text.endswith("\n") else text + "\n", version)


def _reason(exc: BaseException) -> str:
    if isinstance(exc, UnicodeDecodeError):
        return f"not UTF-8 text ({exc.reason} at byte {exc.start})"
    return str(exc)
