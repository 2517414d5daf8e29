"""Property-based fuzzing of the measured-data loader (hypothesis).

Whatever a dataset folder holds — random bytes, CSV-like or TOML-like text
made of the format's own words and numbers in every spelling, a mutated
copy of a real dataset, a folder, a looping or dangling link or a FIFO
where a file should be — ``load_dataset`` either returns a ``Dataset`` or
raises one ``InputError`` with a one-line message. Any other exception, or
a message of several lines, fails."""

import os
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import bact_symbolic
from bact_symbolic.discrepancy.dataset import NOISE_KEYS, TOML_KEYS, Dataset, load_dataset
from bact_symbolic.errors import InputError

EXAMPLE = Path(__file__).parent / "data" / "example-delay"
MODEL = bact_symbolic.load_model()
COLUMNS = {
    "frf": ("q_psf", "velocity_fps", "input", "output", "frequency_hz", "magnitude", "phase_deg", "coherence"),
    "static": ("mach", "q_psf", "theta_t_deg", "delta_te_deg", "delta_us_deg", "delta_ls_deg", "pitch_deg"),
    "rms": ("q_psf", "velocity_fps", "sensor", "rms_g"),
    "flutter": ("mach", "velocity_fps", "q_psf", "frequency_hz"),
}
#: Real files to mutate: the example's (the FRF file cut to its first channel's head).
SAMPLES = {
    "frf": "".join((EXAMPLE / "frf.csv").read_text().splitlines(keepends=True)[:25]),
    "static": (EXAMPLE / "static.csv").read_text(),
    "rms": "q_psf,velocity_fps,sensor,rms_g\n113.4,400,tei,0.0207\n136.1,400,tei,0.034\n",
    "flutter": (EXAMPLE / "flutter.csv").read_text(),
    "dataset.toml": (EXAMPLE / "dataset.toml").read_text() + "[noise]\nstatic_pitch_deg = 0.01\n",
}
WORDS = [
    *MODEL.surface_names, *MODEL.output_names, "le", "TE", " tei ", "flap", "", '"', '""', "'", ",", "\n", "\r", "\x00",
    "nan", "NaN", "inf", "-inf", "infinity", "0_0003", "0x1f", "1e", "e5", "1e308", "-1e308", "1e-300", "1e999",
    "9" * 400, "-0", "+.5", "5.", "1,5", "½", "٣", "\ufeff", "\u2028", "true",
]  # fmt: skip


def numbers():
    floats = st.floats(allow_nan=True, allow_infinity=True)
    return st.one_of(
        floats.map(repr), floats.map(lambda x: f"{x:g}"), floats.map(lambda x: f"{x:.3e}"), st.integers().map(str)
    )


def cells():
    return st.one_of(numbers(), st.sampled_from(WORDS), st.text(max_size=6))


@st.composite
def csv_text(draw, kind: str) -> str:
    header = draw(st.lists(st.sampled_from([*COLUMNS[kind], "comment", "Q_PSF", ""]), max_size=9))
    width = len(header) if header and draw(st.booleans()) else draw(st.integers(0, 9))
    rows = draw(st.lists(st.lists(cells(), min_size=width, max_size=width), max_size=6))
    newline = draw(st.sampled_from(["\n", "\r\n", "\r"]))
    return newline.join(",".join(row) for row in [header, *rows]) + draw(st.sampled_from(["", newline]))


@st.composite
def toml_text(draw) -> str:
    keys = [*TOML_KEYS, "velocty_fps", "Mach", *NOISE_KEYS, "[noise]", "[other]", "noise.rms_log"]
    values = st.one_of(numbers(), st.sampled_from(['"x"', "true", "[1, 2]", "{a = 1}", '"""a\nb"""', "nan", "inf", ""]))
    lines = draw(st.lists(st.tuples(st.sampled_from(keys), values), max_size=6))
    return "\n".join(key if key.startswith("[") else f"{key} = {value}" for key, value in lines)


@st.composite
def mutated(draw, sample: str) -> str:
    text = sample
    for _ in range(draw(st.integers(1, 4))):
        position = draw(st.integers(0, len(text)))
        insert = draw(st.one_of(st.sampled_from(WORDS), st.text(max_size=3)))
        cut = draw(st.integers(0, 3))
        text = text[:position] + insert + text[position + cut :]
    return text


def encoded(text: str):
    return st.sampled_from(["utf-8", "utf-8-sig", "latin-1", "utf-16"]).map(
        lambda encoding: text.encode(encoding, errors="replace")
    )


def content(kind: str):
    """What one dataset file may be: absent, bytes, or a special kind of entry."""
    texts = st.one_of(toml_text(), mutated(SAMPLES[kind])) if kind == "dataset.toml" else None
    if texts is None:
        texts = st.one_of(csv_text(kind), mutated(SAMPLES[kind]))
    return st.one_of(
        st.just(None),
        st.just(SAMPLES[kind].encode()),
        texts.flatmap(encoded),
        st.binary(max_size=64),
        st.sampled_from(["folder", "loop", "dangling", "fifo", "link-to-folder"]),
    )


def make(folder: Path, name: str, what) -> None:
    path = folder / name
    if what is None:
        return
    if isinstance(what, bytes):
        path.write_bytes(what)
    elif what == "folder":
        path.mkdir()
    elif what == "loop":
        path.symlink_to(name)
    elif what == "dangling":
        path.symlink_to("nothing-here")
    elif what == "fifo":
        os.mkfifo(path)
    elif what == "link-to-folder":
        path.symlink_to(".")


FILES = ("dataset.toml", "frf.csv", "static.csv", "rms.csv", "flutter.csv")


@st.composite
def folders(draw) -> list:
    """Each file absent or the good sample, then up to three of them made hostile
    (so that loads succeed often enough to exercise the whole loader)."""
    kinds = [name.removesuffix(".csv") for name in FILES]
    contents = [draw(st.sampled_from([None, SAMPLES[kind].encode()])) for kind in kinds]
    for _ in range(draw(st.integers(0, 3))):
        index = draw(st.integers(0, len(FILES) - 1))
        contents[index] = draw(content(kinds[index]))
    return contents


@settings(max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None)
@given(folders())
def test_loader_loads_or_refuses_in_one_line(contents):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for name, what in zip(FILES, contents, strict=True):
            make(folder, name, what)
        try:
            dataset = load_dataset(folder, MODEL)
        except InputError as error:
            message = str(error)
            assert message and "\n" not in message and "\r" not in message, repr(message)
            return
        assert isinstance(dataset, Dataset) and dataset.kinds
        for channel in dataset.channels:
            assert np.all(np.isfinite(channel.magnitude)) and np.all(np.diff(channel.frequency_hz) > 0)
        if dataset.static is not None:
            assert np.all(np.abs(dataset.static.pitch_deg) <= 90)


@settings(max_examples=30, deadline=None, database=None)
@given(st.sampled_from(["file", "loop", "dangling", "fifo", "missing"]))
def test_a_dataset_path_that_is_not_a_folder_is_refused(kind):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "data"
        if kind == "file":
            path.write_text("q_psf\n1\n")
        elif kind == "loop":
            path.symlink_to("data")
        elif kind == "dangling":
            path.symlink_to("nothing")
        elif kind == "fifo":
            os.mkfifo(path)
        try:
            load_dataset(path, MODEL)
        except InputError as error:
            assert "not a dataset folder" in str(error)
        else:
            raise AssertionError(f"{kind} loaded")
