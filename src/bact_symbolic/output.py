"""Output folders written whole or not at all.

Every ``--out DIR`` of the command line goes through ``output_folder``:

    with output_folder(args.out, "bact plot vg", force=args.force) as folder:
        ...                       # write results into ``folder``
    # now DIR holds exactly what was written, or, after an error or Ctrl-C, is as before

- ``--out`` is checked when the ``with`` is entered, before any work: not
  empty (``""``), not a file or a symbolic link, creatable and writable.
- A folder that is not empty and not an earlier output of the same command
  (outputs are marked with a small ``.bact-output`` file naming the command
  and what it wrote) is refused unless ``force``, and so is an earlier output
  that holds anything else; an earlier output, or with ``force`` any folder,
  is replaced whole, never merged with, except within a ``family`` of
  commands (``bact plot``'s kinds): an earlier output of any of them keeps
  the files it wrote that this one does not write (found by review: a second
  kind's figures in the same folder were refused, and ``--force`` deleted the
  first's). A folder that holds one of the command's own inputs (``keep``)
  is never replaced.
- Results are written into a temporary folder beside DIR, given the usual
  permissions (files 0644, folders 0755), marked, and renamed into place at
  the end. A failure or Ctrl-C on the way removes the temporary folder:
  nothing is left behind.
"""

from __future__ import annotations

import errno
import functools
import os
import shutil
import signal
import tempfile
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, suppress
from pathlib import Path

from bact_symbolic.errors import InputError, Terminated, dropped_stop, raise_interrupt, raise_terminated

#: The file that marks a folder as the output of a command; it holds the command.
MARKER = ".bact-output"
FILE_MODE = 0o644
FOLDER_MODE = 0o755


def _normalized(out: str | os.PathLike) -> Path:
    """``out`` absolute, with its folders resolved (``..``, ``.`` and links above the
    last component), the last component kept as given (a link there is refused by the
    callers): the renames beside it and the checks against inputs then see the real place."""
    raw = Path(out).expanduser().absolute()
    if raw.name in ("", "..", "."):
        return raw.resolve()
    return raw.parent.resolve() / raw.name


def check_output_path(out: str | os.PathLike | None, option: str = "--out") -> Path:
    """``out`` as an absolute path that can be created and written; else InputError naming ``option``."""
    if out is None or not str(out).strip():
        raise InputError(f"{option}: give a folder name (got an empty one)")
    with path_errors(option, out):
        return _check_output_path(out, option)


@contextmanager
def path_errors(option: str, out: str | os.PathLike) -> Iterator[None]:
    """An OSError of a path's checks (a name too long, a loop of links) as an InputError naming ``option``."""
    try:
        yield
    except OSError as error:
        raise InputError(f"{option} {out}: {error.strerror or error}") from None
    except RuntimeError as error:  # (Path.resolve on a loop of symbolic links, Python 3.11)
        raise InputError(f"{option} {out}: {error}") from None


#: The longest file name (bytes) most file systems take, and how much of it the temporary
#: names beside an output keep (".NAME.XXXXXXXX.partial" must fit as well).
NAME_MAX = 255
_AFFIX_NAME = 64


def _affix(name: str) -> str:
    """The part of an output's name its temporary names beside it keep: at most ``_AFFIX_NAME`` bytes."""
    while len(os.fsencode(name)) > _AFFIX_NAME:
        name = name[:-1]
    return name


def _check_name(target: Path, out, option: str) -> None:
    size = len(os.fsencode(target.name))
    if size > NAME_MAX:
        raise InputError(f"{option} {out}: the name has {size} bytes; a file or folder name holds at most {NAME_MAX}")


def _check_output_path(out, option: str) -> Path:
    target = _normalized(out)
    _check_name(target, out, option)
    if target.is_symlink():
        raise InputError(f"{option} {out}: is a symbolic link; give the folder itself")
    if target.exists() and not target.is_dir():
        raise InputError(f"{option} {out}: exists and is not a folder")
    if target.is_dir() and os.path.ismount(target):
        # (found by review: a container's volume as --out gave a traceback after the work, EBUSY on
        # the rename that puts a folder in place whole)
        raise InputError(
            f"{option} {out}: is a mount point, which cannot be replaced whole (the output is written beside "
            "it and renamed into place); give a folder inside it"
        )
    _check_writable_parent(target, out, option)
    if target.exists() and not os.access(target, os.R_OK | os.W_OK | os.X_OK):
        raise InputError(f"{option} {out}: the folder cannot be read and replaced (permissions)")
    return target


def _check_writable_parent(target: Path, out, option: str) -> None:
    """The nearest existing folder above ``target`` is a folder this process can create entries in."""
    existing = target.parent
    while not existing.exists():
        if existing.is_symlink():  # a dangling link on the way
            raise InputError(f"{option} {out}: {existing} is a broken symbolic link")
        existing = existing.parent
    if not existing.is_dir():
        raise InputError(f"{option} {out}: {existing} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(f"{option} {out}: cannot write in {existing}")
    try:  # the permission bits do not tell everything (read-only file systems, /proc, root)
        Path(tempfile.mkdtemp(prefix=".bact-probe.", dir=existing)).rmdir()
    except OSError as error:
        raise InputError(f"{option} {out}: cannot write in {existing} ({error.strerror})") from None


def check_output_file(
    out: str | os.PathLike | None,
    suffix: str | tuple[str, ...],
    option: str = "--out",
    command: str | None = None,
    earlier: Callable[[Path], bool] | None = None,
    force: bool = False,
    keep: Sequence[Path] = (),
) -> Path:
    """``out`` as an absolute path of a ``suffix`` file (or one of several) that can be created
    (or replaced) and written; else InputError naming ``option``. Checked before any work.

    As for folders: a file that is one of the command's inputs, or lies in
    one of its input folders (``keep``), is never replaced; an existing file
    that ``earlier`` does not recognise as an earlier output of ``command`` is
    replaced only with ``force`` (without ``command`` any file is replaced)."""
    if out is None or not str(out).strip():
        raise InputError(f"{option}: give a file name (got an empty one)")
    with path_errors(option, out):
        return _check_output_file(out, suffix, option, command, earlier, force, keep)


def _check_output_file(
    out, suffix: str | tuple[str, ...], option: str, command, earlier, force: bool, keep: Sequence[Path]
) -> Path:
    suffixes = (suffix,) if isinstance(suffix, str) else tuple(suffix)
    named = " or ".join(suffixes)
    target = _normalized(out)
    _check_name(target, out, option)
    if str(out).endswith(("/", os.sep)) or target.is_dir():
        raise InputError(f"{option} {out}: is a folder; give a file name ending in {named}")
    if target.suffix.lower() not in suffixes:
        raise InputError(f"{option} {out}: the file name must end in {named}")
    if target.is_symlink():  # the rename would replace the link, not the file it points to
        raise InputError(f"{option} {out}: is a symbolic link; give the file itself")
    resolved = target.resolve()
    for path in (*keep, *package_folders()):  # (a new file there too: a second run could not replace it)
        kept = Path(path).expanduser().resolve()
        if resolved == kept or kept in resolved.parents:
            verb = "replace" if target.exists() else "write into"
            raise InputError(f"{option} {out}: refusing to {verb} one of the command's inputs ({path})")
    _check_writable_parent(target, out, option)  # (after the guards: not even a probe inside an input)
    if not target.exists():
        return target
    if not target.is_file():  # a FIFO or a device: reading it to recognise it would block
        raise InputError(f"{option} {out}: exists and is not a regular file")
    if command is not None and not force and not (earlier is not None and _recognised(earlier, target)):
        raise InputError(
            f"{option} {out}: the file exists and is not an earlier output of `{command}`; "
            "give a new name, or --force to replace it"
        )
    if not os.access(target, os.W_OK):
        raise InputError(f"{option} {out}: the file cannot be replaced (permissions)")
    return target


def _recognised(earlier: Callable[[Path], bool], path: Path) -> bool:
    """``earlier(path)``, False where the file cannot be read as one."""
    try:
        return bool(earlier(path))
    except Exception:  # any reader's refusal (scipy's MatReadError is neither OSError nor ValueError)
        return False


def write_file(path: Path, write: Callable[[Path], None], option: str = "--out") -> Path:
    """``write(temporary)`` into a temporary file beside ``path`` (its folders
    created), mode 0644, then renamed onto ``path``: the file is whole or absent."""
    created = _make_parents(path.parent, option)
    try:
        handle, name = tempfile.mkstemp(prefix=f".{_affix(path.name)}.", suffix=".partial", dir=path.parent)
    except OSError as error:
        _remove_created(created)
        raise InputError(f"{option} {path}: {error.strerror or error}") from None
    os.close(handle)
    temporary = Path(name)
    try:
        write(temporary)
        temporary.chmod(FILE_MODE)
        with _held_signals(path), _busy(option, path):
            temporary.replace(path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        _remove_created(created)
        raise
    return path


@contextmanager
def _busy(option: str, target: Path) -> Iterator[None]:
    """A rename onto a mount point (a container's bind-mounted file or folder, EBUSY) as an
    InputError naming ``option``: the output cannot be put in place whole there (found by
    review: a traceback after the work; a folder that is a mount point is refused before it)."""
    try:
        yield
    except OSError as error:
        if error.errno != errno.EBUSY:
            raise
        raise InputError(
            f"{option} {target}: cannot be replaced ({error.strerror}: a mount point?); give a path inside it"
        ) from None


def marked_command(folder: Path) -> str | None:
    """The command that wrote ``folder`` (its marker's first line), or None."""
    return _marker(folder)[0]


def _marker(folder: Path) -> tuple[str | None, list[str]]:
    """The command that wrote ``folder`` and the entries it wrote there (the marker's other lines)."""
    command, owners = _owners(folder)
    return command, list(owners)


def _owners(folder: Path) -> tuple[str | None, dict[str, str]]:
    """The command that wrote ``folder`` and, for each entry listed, the command that wrote it: a
    line ``name`` (that command) or, in a folder a family shares, ``name<TAB>command``. Only plain
    names count (found by review: a marker line ``../x`` named a file outside the folder)."""
    try:
        lines = (folder / MARKER).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return None, {}
    if not lines:
        return None, {}
    command, owners = lines[0].strip(), {}
    for line in lines[1:]:
        name, _, owner = line.partition("\t")
        name = name.strip()
        if name and name not in (".", "..") and "/" not in name and "\\" not in name:
            owners[name] = owner.strip() or command
    return command, owners


def check_replaceable(
    target: Path, command: str, force: bool, option: str = "--out", keep: Sequence[Path] = ()
) -> None:
    """Refuse a non-empty ``target`` that is not an earlier output of ``command`` (unless
    ``force``), and any that holds the current folder, the home folder or a path of ``keep``."""
    _check_guards(target, option, keep)
    _check_contents(target, command, force, option)


def _of(marked: str | None, command: str, family: str | None) -> bool:
    """Whether a folder marked by ``marked`` is an output of ``command``, or of its ``family``."""
    if marked == command:
        return True
    return family is not None and marked is not None and (marked == family or marked.startswith(family + " "))


def _check_contents(target: Path, command: str, force: bool, option: str, family: str | None = None) -> None:
    """Refuse a non-empty ``target`` that is not an earlier output of ``command`` or its
    ``family`` (unless ``force``)."""
    if not target.is_dir():
        return
    try:
        entries = sorted(path.name for path in target.iterdir())
    except OSError as error:
        raise InputError(f"{option} {target}: cannot be read ({error.strerror})") from None
    if not entries or force:
        return
    marked, written = _marker(target)
    if _of(marked, command, family):
        command = marked
        # (__pycache__: what Python writes beside modules it imports, as an earlier version did from a model folder)
        added = [name for name in entries if name not in (MARKER, "__pycache__") and name not in written]
        if not written or not added:
            return
        raise InputError(
            f"{option} {target}: an earlier output of `{command}`, but {added[0]} was not written by it; "
            "move it away, or give --force to replace the folder whole"
        )
    raise InputError(
        f"{option} {target}: the folder is not empty and not an earlier output of `{family or command}`; "
        "give an empty or new folder, or --force to replace it whole"
    )


def _check_guards(target: Path, option: str, keep: Sequence[Path]) -> None:
    """Refuse a ``target`` folder that is or holds a guarded folder (``_guarded``), or lies
    in an input folder of ``keep`` or a folder of the package."""
    inputs = [Path(p).absolute() for p in keep]
    inputs += [p.resolve() for p in inputs]
    for path in _guarded(keep):
        if target == path:
            raise InputError(f"{option} {target}: refusing to replace {_guarded_kind(path, inputs)} ({path})")
        if target in path.parents:
            raise InputError(f"{option} {target}: refusing to replace a folder that holds {path}")
    for path in inputs:  # (a new folder there too, as a new file: a second run could not replace it)
        if path in target.parents:
            raise InputError(f"{option} {target}: refusing to write into one of the command's inputs ({path})")
    for path in {*package_folders(), *(folder.resolve() for folder in package_folders())}:
        # (a new folder there too: a second run could not replace it)
        if path in target.parents:
            raise InputError(f"{option} {target}: refusing to write into a folder of the package ({path})")


def _guarded_kind(path: Path, inputs: Sequence[Path]) -> str:
    """What a guarded folder is, in words (for the refusal to replace it)."""
    if path in inputs:
        return "one of the command's inputs"
    for where, words in ((Path.cwd, "the current folder"), (Path.home, "the home folder")):
        with suppress(OSError, RuntimeError, KeyError):
            if path in (where(), where().resolve()):
                return words
    return "a folder of the package"


def _guarded(keep: Sequence[Path]) -> list[Path]:
    """Folders an output may never replace or hold: the current and home folders, the
    package's own (``package_folders``; nor a folder in them) and ``keep``."""
    guarded = [Path(p).absolute() for p in keep] + package_folders()
    for where in (Path.cwd, Path.home):
        with suppress(OSError, RuntimeError, KeyError):  # a removed current folder, no home
            guarded.append(where())
    return list(dict.fromkeys([*guarded, *(path.resolve() for path in guarded)]))  # as given and resolved


#: The installed package's folders: its source, and the project's top-level folders
#: that become its subpackages (``package-dir`` in pyproject.toml).
_PACKAGES = (
    "bact_symbolic",
    "bact_symbolic.derivation",
    "bact_symbolic.generated",
    "bact_symbolic.templates",
    "bact_symbolic.docs",
)


@functools.cache
def _package_folders() -> tuple[Path, ...]:
    import importlib.util

    folders = []
    for name in _PACKAGES:
        with suppress(ImportError, ValueError):
            spec = importlib.util.find_spec(name)
            folders += [Path(path).absolute() for path in (spec.submodule_search_locations or ()) if spec]
    return tuple(folders)


def package_folders() -> list[Path]:
    """The folders the running package is read from (the shipped model and its
    parameters among them): every command's input, whether or not ``--model``
    names a model, so never replaced by an output, nor a file in them."""
    return list(_package_folders())


@contextmanager
def output_folder(
    out: str | os.PathLike | None,
    command: str,
    force: bool = False,
    option: str = "--out",
    keep: Sequence[Path] = (),
    family: str | None = None,
) -> Iterator[Path]:
    """Check ``out`` now; yield a temporary folder to write into; on success
    put it in place of ``out`` whole, else remove it (see the module docstring);
    with ``family``, an earlier output of the family keeps what this does not write."""
    if out is not None and str(out).strip():  # the guards first: not even a probe inside an input
        with path_errors(option, out):
            _check_guards(_normalized(out), option, keep)
    target = check_output_path(out, option)
    _check_contents(target, command, force, option, family)
    with path_errors(option, out):
        created = _make_parents(target.parent, option)
        try:
            temporary = Path(tempfile.mkdtemp(prefix=f".{_affix(target.name)}.", suffix=".partial", dir=target.parent))
        except OSError:
            _remove_created(created)
            raise
    try:
        yield temporary
        written = sorted(path.name for path in temporary.iterdir())
        kept = _kept(target, command, family, written) if not force else {}
        for name in kept:  # (copied: until the rename, the earlier folder stays as it was)
            source = target / name
            if source.is_dir():
                shutil.copytree(source, temporary / name, symlinks=True)
            else:
                shutil.copy2(source, temporary / name, follow_symlinks=False)
        if kept:  # a shared folder: each entry with the command that wrote it
            owners = {name: command for name in written} | kept
            lines = [family, *(f"{name}\t{owners[name]}" for name in sorted(owners))]
        else:
            lines = [command, *written]
        (temporary / MARKER).write_text("".join(f"{line}\n" for line in lines), encoding="utf-8")
        set_modes(temporary)
        with _held_signals(target), _busy(option, target):
            _move_into_place(temporary, target)
    except BaseException:
        shutil.rmtree(temporary, ignore_errors=True)
        _remove_created(created)
        raise


def _kept(target: Path, command: str, family: str | None, written: Sequence[str]) -> dict[str, str]:
    """The entries of an earlier output of ``family`` at ``target`` that the new one keeps, with the
    command that wrote each: those another command of the family wrote and this one does not write
    now (the command's own earlier files go, as from a folder of its own: found by review, they
    stayed where the folder was shared)."""
    if family is None or not target.is_dir():
        return {}
    marked, owners = _owners(target)
    if not _of(marked, command, family):
        return {}
    return {
        name: owner
        for name, owner in owners.items()
        if owner != command and name not in written and name != MARKER and (target / name).exists()
    }


def _remove_created(created: Sequence[Path]) -> None:
    """Remove the folders ``_make_parents`` created (innermost first), as far as they are empty."""
    for folder in reversed(created):
        with suppress(OSError):
            folder.rmdir()


def final_path(path: Path, temporary: Path, out: str | os.PathLike) -> Path:
    """Where ``path``, written under ``temporary``, is once the folder is in place at ``out``."""
    return Path(out) / Path(path).relative_to(temporary)


def set_modes(root: Path) -> None:
    """Files 0644 and folders 0755 under ``root`` (and ``root`` itself): readable by all, whatever the umask."""
    root.chmod(FOLDER_MODE)
    for folder, subfolders, files in os.walk(root):
        for name in subfolders:
            (Path(folder) / name).chmod(FOLDER_MODE)
        for name in files:
            path = Path(folder) / name
            if not path.is_symlink():
                path.chmod(FILE_MODE)


def _make_parents(folder: Path, option: str) -> list[Path]:
    """Create ``folder`` and its missing parents; the ones created, outermost first."""
    missing = []
    while not folder.exists():
        missing.append(folder)
        folder = folder.parent
    created = []
    for path in reversed(missing):
        try:
            path.mkdir(mode=FOLDER_MODE)
        except OSError as error:
            for done in reversed(created):
                done.rmdir()
            raise InputError(f"{option}: cannot create {path} ({error.strerror})") from None
        created.append(path)
    return created


def _move_into_place(temporary: Path, target: Path) -> None:
    """Rename ``temporary`` to ``target``; an old ``target`` is moved aside first and removed after."""
    if not target.exists():
        temporary.rename(target)
        return
    aside = Path(tempfile.mkdtemp(prefix=f".{_affix(target.name)}.", suffix=".old", dir=target.parent))
    aside.rmdir()
    try:
        target.rename(aside)
    except OSError as error:
        if error.errno != errno.EXDEV or not target.is_dir():
            raise
        # overlayfs without redirect_dir (a container's image layer) renames no folder it did not
        # create itself: the old output is removed instead, the new one complete beside it
        shutil.rmtree(target)
        temporary.rename(target)
        return
    try:
        temporary.rename(target)
    except BaseException:
        aside.rename(target)
        raise
    shutil.rmtree(aside, ignore_errors=True)


@contextmanager
def _held_signals(target: Path) -> Iterator[None]:
    """SIGINT and SIGTERM held back while ``target`` is put in place (main
    thread only), so that a stop cannot split the renames or leave the old
    output aside. A signal that comes meanwhile is recorded and raised after,
    as ``KeyboardInterrupt`` or ``Terminated`` with ``target`` as argument (the
    output is in place); where the program had no such handler, it gets the
    signal's own action then. (Blocking the signal would not do: another
    thread, BLAS's, would take it.) An interrupt raised before and dropped
    (``errors.dropped_stop``) stops it before anything is put in place."""
    dropped = dropped_stop()
    if dropped is not None:  # (a Ctrl-C or kill raised where Python dropped it: nothing is put in place)
        raise dropped
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []
    held = (signal.SIGINT, signal.SIGTERM)
    previous = {signum: signal.signal(signum, lambda signum, frame: received.append(signum)) for signum in held}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, signal.SIG_DFL if handler is None else handler)
    for signum in dict.fromkeys(received):
        handler = previous[signum]
        if handler in (signal.default_int_handler, raise_interrupt):
            raise KeyboardInterrupt(str(target))
        if handler is raise_terminated:
            raise Terminated(str(target))
        if callable(handler):
            handler(signum, None)
        elif handler in (signal.SIG_DFL, None):
            os.kill(os.getpid(), signum)
