"""Output folders are written whole or not at all: ``--out`` checked before
any work, foreign folders refused unless --force, old output replaced whole,
nothing left behind by a failure or a Ctrl-C, usual permissions."""

import os
import shutil
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import interrupts
import pytest

import bact_symbolic
from bact_symbolic import cli
from bact_symbolic.errors import InputError
from bact_symbolic.output import MARKER, output_folder

EXAMPLE = Path(__file__).parent / "data" / "example-delay"
PAPER_TABLE6 = Path(bact_symbolic.__file__).parent / "data" / "examples" / "paper-table6"


def entries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def write_two_files(folder: Path) -> None:
    (folder / "a.txt").write_text("a")
    (folder / "sub").mkdir()
    (folder / "sub" / "b.txt").write_text("b")


# ---------------------------------------------------------------- the module


def test_a_new_folder_is_written_whole_with_usual_modes(tmp_path):
    target = tmp_path / "new" / "deeper"
    previous = os.umask(0o077)
    try:
        with output_folder(target, "bact test") as folder:
            assert folder.parent == target.parent and folder != target
            write_two_files(folder)
            assert not target.exists()
    finally:
        os.umask(previous)
    assert entries(target) == [MARKER, "a.txt", "sub"]
    assert (target / MARKER).read_text() == "bact test\na.txt\nsub\n"  # the command, then what it wrote
    assert stat.S_IMODE((target / "a.txt").stat().st_mode) == 0o644
    assert stat.S_IMODE((target / "sub" / "b.txt").stat().st_mode) == 0o644
    assert stat.S_IMODE(target.stat().st_mode) == 0o755
    assert stat.S_IMODE((target / "sub").stat().st_mode) == 0o755
    assert entries(tmp_path / "new") == ["deeper"]  # no temporary folder left beside it


@pytest.mark.parametrize("error", [RuntimeError("boom"), KeyboardInterrupt()])
def test_a_failure_leaves_nothing_behind(tmp_path, error):
    target = tmp_path / "parent" / "out"
    with pytest.raises(type(error)), output_folder(target, "bact test") as folder:
        write_two_files(folder)
        raise error
    assert entries(tmp_path) == []  # neither the output, the temporary folder nor the parent made for it


def test_a_failure_keeps_the_earlier_output(tmp_path):
    target = tmp_path / "out"
    with output_folder(target, "bact test") as folder:
        (folder / "old.txt").write_text("old")
    with pytest.raises(RuntimeError), output_folder(target, "bact test") as folder:
        (folder / "new.txt").write_text("new")
        raise RuntimeError("boom")
    assert entries(target) == [MARKER, "old.txt"] and entries(tmp_path) == ["out"]


def test_an_earlier_output_of_the_same_command_is_replaced_whole(tmp_path):
    target = tmp_path / "out"
    with output_folder(target, "bact test") as folder:
        (folder / "stale.txt").write_text("from the first run")
    with output_folder(target, "bact test") as folder:
        (folder / "fresh.txt").write_text("from the second run")
    assert entries(target) == [MARKER, "fresh.txt"] and entries(tmp_path) == ["out"]


def test_an_earlier_output_is_replaced_where_its_folder_cannot_be_renamed(tmp_path, monkeypatch):
    """On overlayfs (a container's image layer) a folder of a lower layer cannot be renamed
    (EXDEV): the old output is removed and the new one put in place, not a traceback (found by
    review on an overlay mount)."""
    import errno

    target = tmp_path / "out"
    with output_folder(target, "bact test") as folder:
        (folder / "stale.txt").write_text("from the first run")
    rename = Path.rename

    def overlay_rename(self, to):
        if self == target:
            raise OSError(errno.EXDEV, "Invalid cross-device link", str(self))
        return rename(self, to)

    monkeypatch.setattr(Path, "rename", overlay_rename)
    with output_folder(target, "bact test") as folder:
        (folder / "fresh.txt").write_text("from the second run")
    assert entries(target) == [MARKER, "fresh.txt"] and entries(tmp_path) == ["out"]


def test_a_foreign_folder_is_refused_unless_forced(tmp_path):
    target = tmp_path / "mine"
    target.mkdir()
    (target / "thesis.tex").write_text("precious")
    refused = pytest.raises(InputError, match=r"not empty and not an earlier output of `bact test`.*--force")
    with refused, output_folder(target, "bact test"):
        raise AssertionError("no work may start")
    assert entries(target) == ["thesis.tex"]
    with output_folder(target, "bact test", force=True) as folder:
        (folder / "result.txt").write_text("r")
    assert entries(target) == [MARKER, "result.txt"]


@pytest.mark.parametrize("out", ["", "   ", None])
def test_an_empty_name_is_refused(out):
    with pytest.raises(InputError, match=r"^--out: give a folder name"), output_folder(out, "bact test"):
        pass


def test_files_links_and_protected_folders_are_refused(tmp_path, monkeypatch):
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="exists and is not a folder"), output_folder(tmp_path / "file", "t"):
        pass
    with pytest.raises(InputError, match="is not a folder"), output_folder(tmp_path / "file" / "sub", "t"):
        pass
    (tmp_path / "link").symlink_to(tmp_path)
    with pytest.raises(InputError, match="is a symbolic link"), output_folder(tmp_path / "link", "t", force=True):
        pass
    data = tmp_path / "data"
    data.mkdir()
    (data / "frf.csv").write_text("x")
    guarded = pytest.raises(InputError, match="refusing to replace a folder that holds")
    with guarded, output_folder(data, "t", force=True, keep=[data / "frf.csv"]):
        pass
    monkeypatch.chdir(data)
    with pytest.raises(InputError, match=r"refusing to replace the current folder \("), output_folder(".", "t", True):
        pass
    assert (data / "frf.csv").read_text() == "x"


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere: permissions cannot refuse it")
def test_an_unwritable_place_is_refused_before_any_work(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        with pytest.raises(InputError, match="cannot write in"), output_folder(locked / "out", "t"):
            raise AssertionError("no work may start")
    finally:
        locked.chmod(0o755)
    assert entries(locked) == []


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs a /proc file system")
def test_a_place_nobody_can_write_is_refused_even_for_root(monkeypatch, capsys):
    """/proc accepts no folders, whatever the permission bits say (root passes them all)."""
    from bact_symbolic.discrepancy import workflow

    monkeypatch.setattr(workflow, "run", lambda *a, **k: pytest.fail("the workflow must not start"))
    for argv in (["discrepancy", str(PAPER_TABLE6)], ["plot", "vg"]):
        assert cli.main([*argv, "--out", "/proc/bact-symbolic-out"]) == 2
        err = capsys.readouterr().err
        assert (
            err.startswith("bact: error: --out /proc/bact-symbolic-out: cannot write in /proc") and err.count("\n") == 1
        )


# ---------------------------------------------------------------- the commands


def test_plot_out_rules(tmp_path, capsys):
    out = tmp_path / "figures"
    assert cli.main(["plot", "bode", "--out", str(out), "--points", "50"]) == 0
    assert entries(out) == [MARKER, "bode.pdf", "bode.png"]
    assert capsys.readouterr().out.split() == [str(out / "bode.png"), str(out / "bode.pdf")]
    assert cli.main(["plot", "bode", "--out", str(out), "--points", "60"]) == 0  # its own output: replaced
    bode = (out / "bode.png").read_bytes()
    # another kind adds to it, keeping the bode figures as they were (found by review: it was refused, and
    # --force then deleted them)
    assert cli.main(["plot", "vg", "--out", str(out), "--points", "50"]) == 0
    assert entries(out) == [MARKER, "bode.pdf", "bode.png", "vg.pdf", "vg.png"]
    assert (out / "bode.png").read_bytes() == bode
    owners = ["bact plot", "bode.pdf\tbact plot bode", "bode.png\tbact plot bode", "vg.pdf\tbact plot vg"]
    assert (out / MARKER).read_text().splitlines() == [*owners, "vg.png\tbact plot vg"]
    assert cli.main(["plot", "bode", "--out", str(out), "--points", "50"]) == 0  # and the kinds take turns
    assert (
        entries(out) == [MARKER, "bode.pdf", "bode.png", "vg.pdf", "vg.png"] and (out / "bode.png").read_bytes() != bode
    )
    # a kind's own earlier files go, as from a folder of its own; a marker line naming a path outside
    # the folder is no entry of it (found by review: both were kept, the second with a traceback)
    (out / "bode-old.png").write_text("stale")
    (tmp_path / "outside.txt").write_text("mine")
    marker = (out / MARKER).read_text() + "bode-old.png\tbact plot bode\n../outside.txt\tbact plot vg\n"
    (out / MARKER).write_text(marker)
    assert cli.main(["plot", "bode", "--out", str(out), "--points", "50"]) == 0
    assert entries(out) == [MARKER, "bode.pdf", "bode.png", "vg.pdf", "vg.png"]
    assert (tmp_path / "outside.txt").read_text() == "mine"
    (tmp_path / "outside.txt").unlink()
    capsys.readouterr()
    other = tmp_path / "other"
    other.mkdir()
    (other / MARKER).write_text("bact export matlab\nbact_state_space.m\n")
    (other / "bact_state_space.m").write_text("% mine")
    assert cli.main(["plot", "vg", "--out", str(other), "--points", "50"]) == 2  # another command's: refused
    assert "not an earlier output of `bact plot`" in capsys.readouterr().err
    shutil.rmtree(other)
    assert cli.main(["plot", "vg", "--out", str(out), "--points", "50", "--force"]) == 0
    assert entries(out) == [MARKER, "vg.pdf", "vg.png"]  # --force replaces it whole: no stale bode files
    assert entries(tmp_path) == ["figures"]
    assert all(stat.S_IMODE(p.stat().st_mode) == 0o644 for p in out.iterdir())
    (out / "notes.txt").write_text("mine")  # a file of the user's in an earlier output: not replaced silently
    assert cli.main(["plot", "vg", "--out", str(out), "--points", "50"]) == 2
    assert "an earlier output of `bact plot vg`, but notes.txt was not written by it" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "mine"


def test_an_out_that_holds_an_input_is_never_replaced(tmp_path, capsys):
    """Not even with --force: the samples, the system file, the model folder of the command itself."""
    model = bact_symbolic.load_model()
    folder = tmp_path / "work"
    folder.mkdir()
    (folder / "s.csv").write_text(f"K_theta\n{model.parameters['K_theta']}\n")
    (folder / "my-system.toml").write_text("[surfaces]\n")
    cases = [
        ["montecarlo", "--samples-file", str(folder / "s.csv"), "--out", str(folder), "--force"],
        ["derive", "--system", str(folder / "my-system.toml"), "--out", str(folder), "--force"],
    ]
    for argv in cases:
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert "refusing to replace a folder that holds" in err and len(err.splitlines()) == 1, err
    assert entries(folder) == ["my-system.toml", "s.csv"]


def test_discrepancy_out_is_checked_before_any_work(tmp_path, monkeypatch, capsys):
    from bact_symbolic.discrepancy import workflow

    def no_work(*args, **kwargs):
        raise AssertionError("the workflow must not start")

    monkeypatch.setattr(workflow, "run", no_work)
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "notes.txt").write_text("mine")
    (tmp_path / "file").write_text("x")
    cases = {
        "": "--out: give a folder name",
        str(tmp_path / "busy"): "not an earlier output of `bact discrepancy`",
        str(tmp_path / "file"): "exists and is not a folder",
        str(tmp_path / "file" / "sub"): "is not a folder",
        str(PAPER_TABLE6): "refusing to replace one of the command's inputs",
    }
    for out, message in cases.items():
        force = ["--force"] if out == str(PAPER_TABLE6) else []
        assert cli.main(["discrepancy", str(PAPER_TABLE6), "--out", out, *force]) == 2
        err = capsys.readouterr().err
        assert len(err.splitlines()) == 1 and message in err, err
    assert entries(tmp_path) == ["busy", "file"] and entries(tmp_path / "busy") == ["notes.txt"]


def test_discrepancy_writes_its_folder_whole(tmp_path, capsys):
    out = tmp_path / "result"
    assert cli.main(["discrepancy", str(PAPER_TABLE6), "--out", str(out), "--json"]) == 0
    assert (out / MARKER).read_text().splitlines()[0] == "bact discrepancy"
    assert {"summary.md", "result.json", "static.png", "model"} <= set(entries(out))
    for path in out.rglob("*"):
        assert stat.S_IMODE(path.stat().st_mode) == (0o755 if path.is_dir() else 0o644), path
    assert entries(tmp_path) == ["result"]
    # its model is one for --model, not a derive output: --check says so (it failed with a
    # 473-line diff and a remedy that would have replaced the fit; found by review)
    capsys.readouterr()
    assert cli.main(["derive", "--check", "--out", str(out / "model")]) == 2
    err = capsys.readouterr().err
    assert "the model of a `bact discrepancy` output" in err and err.count("\n") == 1, err


def test_a_refused_dataset_writes_nothing(tmp_path, capsys):
    data = tmp_path / "data"
    data.mkdir()
    (data / "static.csv").write_text((PAPER_TABLE6 / "static.csv").read_text().replace("112", "1e308", 1))
    assert cli.main(["discrepancy", str(data), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("bact: error: static.csv, line 2, column q_psf: 1e308 is outside") and err.count("\n") == 1
    assert entries(tmp_path) == ["data"]


def test_derive_refuses_outside_a_checkout(monkeypatch, tmp_path):
    """Installed (the generated package under site-packages), bact derive writes only where --out says."""
    from bact_symbolic.derivation import generate

    assert generate.checkout_root() is not None  # the tests run from the checkout
    installed = tmp_path / "lib" / "python3.11" / "site-packages" / "bact_symbolic" / "generated"
    installed.mkdir(parents=True)
    monkeypatch.setattr(generate, "installed_output_dir", lambda: installed)
    assert generate.checkout_root() is None
    with pytest.raises(InputError, match="give --out DIR"):
        generate.default_output_dir()


def test_derive_check_names_a_toolchain_that_differs(monkeypatch, tmp_path, capsys):
    from bact_symbolic.derivation import generate

    header = "# with the template templates/python/linear_model.py.jinja (SymPy 0.1, Jinja2 0.2, ruff 0.3).\n"
    (tmp_path / "bact_linear.py").write_text("# Generated by bact_symbolic\n" + header)
    # a model folder (``--check`` refuses any other): a manifest and the files it names
    from bact_symbolic.model_folder import MANIFEST_FORMAT, MANIFEST_NAME, PARAMETER_FILE, SYSTEM_FILE

    (tmp_path / MANIFEST_NAME).write_text(f'{{"format": "{MANIFEST_FORMAT}"}}\n')
    (tmp_path / PARAMETER_FILE).write_text("")
    (tmp_path / SYSTEM_FILE).write_text("")
    monkeypatch.setattr(generate, "render_system", lambda system: {"bact_linear.py": "derived\n"})
    monkeypatch.setattr(generate, "toolchain_versions", lambda: "SymPy 9, Jinja2 9, ruff 9")
    assert generate.recorded_toolchain(tmp_path) == "SymPy 0.1, Jinja2 0.2, ruff 0.3"
    assert generate.run(str(tmp_path), check=True) == 1
    err = capsys.readouterr().err
    assert (
        "toolchain differs" in err and "SymPy 0.1, Jinja2 0.2, ruff 0.3" in err and "SymPy 9, Jinja2 9, ruff 9" in err
    )
    assert f"bact derive --system SYSTEM.toml --out {tmp_path}" in err  # (its own system, not the shipped one)


def test_generated_files_are_0644_whatever_the_umask(tmp_path):
    from bact_symbolic.derivation import generate

    previous = os.umask(0o077)
    try:
        written = generate.write_files({"a.py": "x = 1\n", "b.py": "y = 2\n"}, tmp_path / "gen")
    finally:
        os.umask(previous)
    assert [stat.S_IMODE(p.stat().st_mode) for p in written] == [0o644, 0o644]
    assert entries(tmp_path / "gen") == ["a.py", "b.py"]


def test_the_actual_committed_header_names_the_toolchain():
    from bact_symbolic.derivation import generate

    recorded = generate.recorded_toolchain(generate.installed_output_dir())
    assert recorded is not None and recorded.startswith("SymPy ") and "ruff " in recorded


# ---------------------------------------------------------------- Ctrl-C


def _children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs /proc to find the worker processes")
def test_ctrl_c_stops_the_workers_writes_nothing_and_exits_130(tmp_path):
    """A real SIGINT to the process group (what Ctrl-C at a terminal sends) once
    the derivation workers are running and the fits are under way."""
    out = tmp_path / "out"
    process = interrupts.start(["discrepancy", str(EXAMPLE), "--out", str(out)], cwd=tmp_path)
    try:
        deadline = time.monotonic() + 60
        while not _children(process.pid) and time.monotonic() < deadline and process.poll() is None:
            time.sleep(0.1)
        workers = _children(process.pid)
        assert workers, "the derivation worker did not start"
        time.sleep(1.5)  # the fits are running, the derivations too
        stdout, stderr = interrupts.interrupt(process, timeout=30)
    finally:
        interrupts.kill_if_running(process)
    assert process.returncode == 130
    assert stderr == "bact: interrupted; nothing written\n" and stdout == ""
    assert entries(tmp_path) == []
    time.sleep(0.2)
    assert [pid for pid in workers if Path(f"/proc/{pid}").exists()] == []


def test_sigterm_removes_the_partial_output_and_exits_143(tmp_path):
    """``kill`` (SIGTERM) while the output is being written: as a Ctrl-C, the
    temporary folder is removed and the command says so in one line."""
    process = subprocess.Popen(
        [sys.executable, "-m", "bact_symbolic", "derive", "--out", str(tmp_path / "model")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
        preexec_fn=lambda: signal.signal(signal.SIGTERM, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 60
        while not list(tmp_path.glob(".model.*.partial")) and time.monotonic() < deadline and process.poll() is None:
            time.sleep(0.02)
        assert list(tmp_path.glob(".model.*.partial")), "the temporary output folder did not appear"
        process.send_signal(signal.SIGTERM)
        stdout, stderr = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert (process.returncode, stderr, stdout) == (143, "bact: terminated; nothing written\n", "")
    assert entries(tmp_path) == []


def test_stopped_idle_workers_end_quietly():
    """``worker_pool`` ends its workers with SIGTERM: a forked worker must not
    run the program's SIGTERM handler (it raised ``Terminated`` and printed a
    traceback when the worker was idle)."""
    script = (
        "import signal, time\n"
        "from bact_symbolic.errors import raise_terminated\n"
        "from bact_symbolic.workers import worker_pool\n"
        "signal.signal(signal.SIGTERM, raise_terminated)\n"
        "try:\n"
        "    with worker_pool(1) as pool:\n"
        "        assert pool.submit(abs, -1).result() == 1\n"
        "        time.sleep(0.5)  # the worker waits for work\n"
        "        raise KeyboardInterrupt\n"
        "except KeyboardInterrupt:\n"
        "    print('stopped')\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert (result.returncode, result.stdout, result.stderr) == (0, "stopped\n", "")


@pytest.mark.parametrize("stop", ["SIGINT", "SIGTERM"])
def test_a_stop_during_the_renames_comes_after_them_and_says_the_output_is_whole(tmp_path, monkeypatch, capsys, stop):
    """A Ctrl-C or kill that arrives while the output is put in place waits for
    the renames, then stops the command, which says that the output was written."""
    from bact_symbolic import output
    from bact_symbolic.errors import raise_terminated

    place = output._move_into_place

    def signalled(temporary, target):
        os.kill(os.getpid(), getattr(signal, stop))
        place(temporary, target)

    monkeypatch.setattr(output, "_move_into_place", signalled)
    previous = signal.signal(signal.SIGTERM, raise_terminated)  # as the program has it
    try:
        status = cli.main(["derive", "--out", str(tmp_path / "model")])
    finally:
        signal.signal(signal.SIGTERM, previous)
    what, code = ("interrupted", 130) if stop == "SIGINT" else ("terminated", 143)
    assert status == code
    assert capsys.readouterr().err == f"bact: {what}; {tmp_path / 'model'} was written whole\n"
    assert (tmp_path / "model" / "manifest.json").is_file() and entries(tmp_path) == ["model"]


class _DroppedInterrupt:
    """Collected at once, its ``__del__`` sends this process a SIGINT (or ``signum``): the
    handler raises ``KeyboardInterrupt`` there, where Python drops it (as in a weakref
    callback while matplotlib draws: found by review, 3 of 50 Ctrl-C's exited 0)."""

    def __init__(self, signum: int = signal.SIGINT):
        self.signum = signum

    def __del__(self):
        os.kill(os.getpid(), self.signum)


def _program(monkeypatch, argv: list[str]) -> int:
    """``cli.program`` (the ``bact`` program, its signal handlers) run here on ``argv``."""
    monkeypatch.setattr(sys, "argv", ["bact", *argv])
    handlers = {signum: signal.getsignal(signum) for signum in (signal.SIGINT, signal.SIGTERM)}
    monkeypatch.setattr(sys, "unraisablehook", sys.unraisablehook)  # (restored after: the program sets its own)
    try:
        return cli.program()
    finally:
        for signum, handler in handlers.items():
            signal.signal(signum, handler)


@pytest.mark.parametrize("stop", ["SIGINT", "SIGTERM"])
def test_a_dropped_interrupt_still_stops_the_output(tmp_path, monkeypatch, capsys, stop):
    """A Ctrl-C (or kill) that Python dropped before the output is put in place: nothing
    is put in place, exit 130 (143), as for one that is not dropped, and the drop prints
    no traceback."""
    from bact_symbolic import output

    modes = output.set_modes

    def dropping(folder):
        _DroppedInterrupt(getattr(signal, stop))
        return modes(folder)

    monkeypatch.setattr(output, "set_modes", dropping)
    what, code = ("interrupted", 130) if stop == "SIGINT" else ("terminated", 143)
    assert _program(monkeypatch, ["derive", "--out", str(tmp_path / "model")]) == code
    err = capsys.readouterr().err
    assert err == f"bact: {what}; nothing written\n"  # (and no traceback of the drop)
    assert entries(tmp_path) == []


def test_a_dropped_interrupt_still_ends_the_program_with_130(monkeypatch, capsys):
    """A command without an output folder, interrupted where Python dropped it: its work
    done, the program still says it was interrupted, exit 130; without the drop, 0."""
    assert _program(monkeypatch, ["flutter", "--velocity-fps", "400"]) == 0
    capsys.readouterr()
    parser = cli.build_parser

    def dropping(*args, **kwargs):
        _DroppedInterrupt()
        return parser(*args, **kwargs)

    monkeypatch.setattr(cli, "build_parser", dropping)
    assert _program(monkeypatch, ["flutter", "--velocity-fps", "400"]) == 130
    err = capsys.readouterr().err
    assert err == "bact: interrupted\n"


def test_a_symbolic_link_as_out_file_is_refused_and_both_stay(tmp_path):
    """``--out FILE`` that is a symbolic link is refused, as a linked folder
    is: the rename would have replaced the link with a regular file, leaving
    the file it points to as it was. Neither the link nor its target changes."""
    from bact_symbolic.output import check_output_file

    target = tmp_path / "real.toml"
    target.write_text("kept\n")
    link = tmp_path / "link.toml"
    link.symlink_to(target)
    with pytest.raises(InputError, match=r"^--out .*link\.toml: is a symbolic link; give the file itself$"):
        check_output_file(link, ".toml", force=True)
    assert link.is_symlink() and target.read_text() == "kept\n"
    assert check_output_file(target, ".toml", force=True) == target


def test_the_package_own_folders_are_never_replaced_even_without_model():
    """The shipped model (generated/), its parameter file and the source are
    inputs of every command, though no --model names them: an --out that is
    or holds one of them is refused, with --force too, and so is a file in
    them. (Checked on the checks themselves: on the code before, these
    calls passed, and a command went on to delete the shipped model.)"""
    from bact_symbolic.generated import bact_linear
    from bact_symbolic.output import check_output_file, check_replaceable
    from bact_symbolic.parameters import default_parameter_file

    shipped_model = Path(bact_linear.__file__).parent
    parameter_folder = default_parameter_file().parent
    package = Path(bact_symbolic.__file__).parent
    for folder in (shipped_model, package, package.parent, shipped_model.parent):
        with pytest.raises(InputError, match=r"refusing to replace (a folder that holds|a folder of the package)"):
            check_replaceable(folder.absolute(), "bact plot vg", force=True)
    for folder in (parameter_folder, shipped_model / "matlab", shipped_model / "new-output"):  # in the package's
        with pytest.raises(InputError, match="refusing to write into a folder of the package"):
            check_replaceable(folder.absolute(), "bact plot vg", force=True)
    example = package / "data" / "examples" / "controllers" / "lqg-te-170psf.toml"
    with pytest.raises(InputError, match="refusing to replace one of the command's inputs"):
        check_output_file(example, ".toml", command="bact design lqg", force=True)
    assert example.is_file() and (shipped_model / "bact_linear.py").is_file()


def test_dotdot_in_out_names_the_real_folder(tmp_path):
    """``--out sib/../out``: the earlier output is replaced (not lost aside), and a
    folder that holds an input is still refused, with --force too."""
    (tmp_path / "sib").mkdir()
    target = tmp_path / "out"
    with output_folder(target, "bact test") as folder:
        (folder / "a.txt").write_text("a")
    with output_folder(tmp_path / "sib" / ".." / "out", "bact test") as folder:
        (folder / "b.txt").write_text("b")
    assert entries(target) == [MARKER, "b.txt"]
    assert entries(tmp_path) == ["out", "sib"]  # nothing left aside
    (target / "input.toml").write_text("x")
    with (
        pytest.raises(InputError, match="holds"),
        output_folder(tmp_path / "sib" / ".." / "out", "bact test", force=True, keep=[target / "input.toml"]),
    ):
        pass
    assert (target / "input.toml").exists()


def test_a_new_out_file_in_an_input_or_package_folder_is_refused(tmp_path):
    """A new file inside a command's input folder or the package was written, and the same command
    then refused to run again (the file had become one of its inputs): it is refused the first time."""
    from bact_symbolic.output import check_output_file

    package = Path(bact_symbolic.__file__).parent
    model = tmp_path / "my-model"
    model.mkdir()
    for out, keep in ((package / "data" / "new.toml", ()), (model / "new.toml", (model,))):
        with pytest.raises(InputError, match=r"refusing to write into one of the command's inputs"):
            check_output_file(out, ".toml", command="bact design lqg", keep=keep, force=True)
        assert not out.exists()


def test_an_out_folder_inside_an_input_folder_is_refused(tmp_path, capsys):
    """As a new file there is: ``export matlab --model M --out M/sub`` wrote into the model
    folder it read, where ``export mat --out M/x.mat`` was refused (found by review)."""
    model = tmp_path / "model"
    assert cli.main(["derive", "--out", str(model)]) == 0
    capsys.readouterr()
    before = entries(model)
    for argv in (["export", "matlab"], ["plot", "vg"]):
        out = model / "sub"
        assert cli.main([*argv, "--model", str(model), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert f"refusing to write into one of the command's inputs ({model})" in err and err.count("\n") == 1, err
    assert entries(model) == before


def test_a_refused_out_makes_no_probe_inside_the_input(tmp_path, monkeypatch):
    """The guards come before the write probe (a .bact-probe folder was made and removed in
    the input folder before the refusal; found by review, with strace)."""
    import tempfile

    from bact_symbolic import output
    from bact_symbolic.output import check_output_file

    model = tmp_path / "model"
    model.mkdir()
    probed = []
    real = tempfile.mkdtemp

    def mkdtemp(*args, **kwargs):
        probed.append(Path(kwargs.get("dir", "")))
        return real(*args, **kwargs)

    monkeypatch.setattr(output.tempfile, "mkdtemp", mkdtemp)
    refused = pytest.raises(InputError, match="refusing to write into one of the command's inputs")
    with refused, output_folder(model / "figs", "bact plot vg", keep=[model]):
        pass
    with pytest.raises(InputError, match="refusing to write into one of the command's inputs"):
        check_output_file(model / "x.mat", ".mat", keep=[model])
    assert probed == [] and entries(model) == []


def test_an_out_file_that_is_a_fifo_is_refused_without_blocking(tmp_path):
    """Recognising an earlier output reads the file: a FIFO would block for ever."""
    from bact_symbolic.output import check_output_file

    fifo = tmp_path / "f.toml"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match=r"^--out .*f\.toml: exists and is not a regular file$"):
        check_output_file(fifo, ".toml", command="bact design lqg", earlier=lambda path: path.read_text() == "")


def test_an_existing_file_that_is_not_a_mat_file_is_named_not_a_traceback(tmp_path):
    """scipy's MatReadError (neither OSError nor ValueError) escaped the check of an earlier output."""
    (tmp_path / "e.mat").write_text("x")
    result = subprocess.run(
        [sys.executable, "-m", "bact_symbolic", "export", "mat", "--q-psf", "100", "--out", str(tmp_path / "e.mat")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "the file exists and is not an earlier output of `bact export mat`" in result.stderr
    assert (tmp_path / "e.mat").read_text() == "x"


def test_a_mount_point_as_out_is_refused_before_the_work(tmp_path, monkeypatch, capsys):
    """A container's volume given as --out was a traceback after the work (EBUSY: a mount point
    cannot be renamed, found by review): it is refused first, in one line, and left as it was."""
    volume = tmp_path / "volume"
    volume.mkdir()
    (volume / "kept.txt").write_text("x")
    real = os.path.ismount
    monkeypatch.setattr(os.path, "ismount", lambda path: Path(path) == volume or real(path))
    for argv in (["plot", "vg", "--points", "11"], ["derive"], ["export", "matlab"]):
        assert cli.main([*argv, "--out", str(volume), "--force"]) == 2, argv
        err = capsys.readouterr().err
        assert err == f"bact: error: --out {volume}: is a mount point, which cannot be replaced whole " + (
            "(the output is written beside it and renamed into place); give a folder inside it\n"
        )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["volume"] and (volume / "kept.txt").read_text() == "x"


def test_a_rename_onto_a_mount_point_is_one_line(tmp_path, monkeypatch, capsys):
    """A bind-mounted file as --out (EBUSY at the rename that puts it in place, after the work) was a
    traceback (found by review): one line naming the option, and the file as it was."""
    import errno as errnos

    out = tmp_path / "k.mat"
    out.write_bytes(b"the volume's")

    def busy(self, target):
        raise OSError(errnos.EBUSY, "Device or resource busy", str(self), str(target))

    monkeypatch.setattr(Path, "replace", busy)
    argv = ["export", "mat", "--q-psf", "100", "--velocity-fps", "400", "--out", str(out), "--force"]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    busy_text = "cannot be replaced (Device or resource busy: a mount point?); give a path inside it"
    assert err == f"bact: error: --out {out}: {busy_text}\n"
    assert out.read_bytes() == b"the volume's" and sorted(p.name for p in tmp_path.iterdir()) == ["k.mat"]
