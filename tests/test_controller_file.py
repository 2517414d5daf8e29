"""Controller files: TOML and .mat read, written back exactly, and every bad
file refused in one line that names the file and the key."""

import hashlib

import numpy as np
import pytest
from scipy.io import savemat

import controllers
from bact_symbolic.controller.file import load_controller, make_controller, write_controller
from bact_symbolic.errors import InputError


def sparse_zeros(shape: tuple[int, int]):
    from scipy.sparse import csc_matrix

    return csc_matrix(np.zeros(shape))


GOOD = controllers.CONTROLLERS["mimo"]


def test_toml_is_read(model, tmp_path):
    K = load_controller(controllers.write(tmp_path, "mimo"), model)
    assert K.inputs == ("tei", "teo", "pitch") and K.outputs == ("te_cmd", "us_cmd")
    np.testing.assert_array_equal(K.A, [[-8.0, 3.0], [-3.0, -8.0]])
    assert K.B.shape == (2, 3) and K.C.shape == (2, 2) and K.D.shape == (2, 3)
    assert K.dt == 0.0 and K.delay_samples == 0 and not K.digital and K.order == 2


def test_static_gain_and_digital(model, tmp_path):
    K = load_controller(controllers.write(tmp_path, "digital-static-delay"), model)
    assert K.order == 0 and K.B.shape == (0, 1) and K.C.shape == (1, 0)
    assert K.digital and K.dt == 0.004 and K.delay_samples == 2


def test_written_file_reads_back_exactly(model, tmp_path):
    rng = np.random.default_rng(3)
    A = rng.normal(size=(3, 3)) * 1e3
    A[0, 0], A[1, 2] = 1e-300, -98765432.123456789  # extremes (within the entry range) round-trip too
    K = make_controller(
        ["lei", "pitch"], ["ls_cmd"], A, rng.normal(size=(3, 2)) / 7,
        rng.normal(size=(1, 3)) * 1e-9, rng.normal(size=(1, 2)), dt=0.0025, delay_samples=3,
        design={"method": "test", "weights": {"a": 1.5}, "names": ["x", "y"]},
    )  # fmt: skip
    path = write_controller(K, tmp_path / "k.toml", comments=["a comment"])
    back = load_controller(path, model)
    for key in "ABCD":
        np.testing.assert_array_equal(getattr(back, key), getattr(K, key))
    assert (back.inputs, back.outputs, back.dt, back.delay_samples) == (K.inputs, K.outputs, 0.0025, 3)
    assert back.design == {"method": "test", "weights": {"a": 1.5}, "names": ["x", "y"]}
    # the header, then the digest of the text below it (an edited design file is the user's)
    header, digest, body = path.read_text().split("\n", 2)
    assert header == "# a comment" and body.startswith("[controller]\n")
    assert digest == "# sha256 of the lines below: " + hashlib.sha256(body.encode()).hexdigest()


def test_mat_file_variables_and_struct(model, tmp_path):
    A = np.array([[-8.0, 3.0], [-3.0, -8.0]])
    B = np.array([[1.0, -0.5, 2.0], [0.3, 1.0, -1.0]])
    C = np.array([[-0.04, 0.01], [0.02, 0.03]])
    D = np.array([[-0.01, 0.004, 0.05], [0.002, -0.003, 0.0]])
    toml = load_controller(controllers.write(tmp_path, "mimo"), model)
    # variables, names as cell arrays
    names = {
        "inputs": np.array(["tei", "teo", "pitch"], dtype=object),
        "outputs": np.array(["te_cmd", "us_cmd"], dtype=object),
    }
    savemat(tmp_path / "vars.mat", {**names, "A": A, "B": B, "C": C, "D": D})
    # one struct, names as char matrices (padded rows), digital
    struct = {"inputs": ["tei", "teo", "pitch"], "outputs": ["te_cmd", "us_cmd"], "A": A, "B": B, "C": C, "D": D}
    savemat(tmp_path / "struct.mat", {"controller": struct | {"dt": 0.01, "delay_samples": 1}})
    for name in ("vars.mat", "struct.mat"):
        K = load_controller(tmp_path / name, model)
        assert (K.inputs, K.outputs) == (toml.inputs, toml.outputs)
        for key in "ABCD":
            np.testing.assert_array_equal(getattr(K, key), getattr(toml, key))
    K = load_controller(tmp_path / "struct.mat", model)
    assert K.dt == 0.01 and K.delay_samples == 1


def test_mat_static_gain(model, tmp_path):
    savemat(
        tmp_path / "gain.mat",
        {"inputs": np.array(["tei"], dtype=object), "outputs": np.array(["te_cmd"], dtype=object),
         "A": np.zeros((0, 0)), "B": np.zeros((0, 1)), "C": np.zeros((1, 0)), "D": np.array([[-0.02]])},
    )  # fmt: skip
    K = load_controller(tmp_path / "gain.mat", model)
    assert K.order == 0 and K.D.tolist() == [[-0.02]]


@pytest.mark.parametrize(
    "fields, message",
    [
        ({"dt": np.array(True)}, r"key dt: must be a number, got the logical true"),
        ({"dt": 0.005, "delay_samples": np.array(True)}, r"key delay_samples: must be a number, got the logical true"),
        ({"controller.dt": np.array(True)}, r"key controller\.dt: must be a number, got the logical true"),
        ({"D": np.array([[True]])}, r"key D: must hold numbers, got a logical array"),
    ],
)
def test_mat_logicals_are_refused(model, tmp_path, fields, message):
    """A MATLAB logical is not a number (found by review: scipy read a logical dt of true as
    uint8 1, and the loop was closed as digital at 1 s)."""
    names = {"inputs": np.array(["tei"], dtype=object), "outputs": np.array(["te_cmd"], dtype=object)}
    gain = names | {"A": np.array([[0.9]]), "B": np.array([[1.0]]), "C": np.array([[-0.004]]), "D": np.array([[-0.01]])}
    struct = {k.removeprefix("controller."): v for k, v in fields.items() if k.startswith("controller.")}
    variables = gain | {k: v for k, v in fields.items() if not k.startswith("controller.")}
    savemat(tmp_path / "k.mat", {"controller": gain | struct} if struct else variables)
    with pytest.raises(InputError, match=r"k\.mat: " + message):
        load_controller(tmp_path / "k.mat", model)


def test_a_mat_file_without_variables_says_so(model, tmp_path):
    savemat(tmp_path / "empty.mat", {})
    with pytest.raises(InputError, match=r"empty\.mat: a MAT-file without variables"):
        load_controller(tmp_path / "empty.mat", model)


def test_mat_static_gain_of_octave_has_no_time_base(model, tmp_path):
    """GNU Octave's ``ss(D).Ts`` is -2 (a gain with no time base): a static gain reads as
    continuous, as the documented ``'dt', K.Ts`` recipe gives it; a controller with states
    and that Ts is refused, naming Octave's convention."""
    names = {"inputs": np.array(["tei"], dtype=object), "outputs": np.array(["te_cmd"], dtype=object)}
    gain = {"A": np.zeros((0, 0)), "B": np.zeros((0, 1)), "C": np.zeros((1, 0)), "D": np.array([[-0.02]])}
    savemat(tmp_path / "octave-gain.mat", {"controller": names | gain | {"dt": -2.0}})
    K = load_controller(tmp_path / "octave-gain.mat", model)
    assert K.order == 0 and K.dt == 0.0 and not K.digital and K.D.tolist() == [[-0.02]]
    states = {"A": np.array([[-1.0]]), "B": np.array([[1.0]]), "C": np.array([[-0.01]]), "D": np.array([[0.0]])}
    savemat(tmp_path / "octave-states.mat", {"controller": names | states | {"dt": -2.0}})
    with pytest.raises(InputError, match=r"key controller\.dt: .* got -2 \(GNU Octave's Ts = -2 of a static gain"):
        load_controller(tmp_path / "octave-states.mat", model)


BAD = [
    # (replace in the good text, or the whole text; the message's key part)
    (("B = [[1.0, -0.5, 2.0], [0.3, 1.0, -1.0]]", "B = [[1.0, -0.5], [0.3, 1.0]]"), "key controller.B: must be 2 x 3"),
    (("C = [[-0.04, 0.01], [0.02, 0.03]]", "C = [[-0.04, 0.01]]"), "key controller.C: must be 2 x 2"),
    (
        ("A = [[-8.0, 3.0], [-3.0, -8.0]]", "A = [[-8.0, 3.0, 1.0], [-3.0, -8.0, 1.0]]"),
        "key controller.A: must be square",
    ),
    (
        ("D = [[-0.01, 0.004, 0.05], [0.002, -0.003, 0.0]]", "D = [[-0.01, 0.004], [0.002, -0.003]]"),
        "key controller.D: must be 2 x 3",
    ),
    (
        ('"tei", "teo", "pitch"', '"tei", "tex", "pitch"'),
        "key controller.inputs: unknown plant output 'tex': choose from lei, leo, tei, teo, pitch, plunge",
    ),
    (
        ('"te_cmd", "us_cmd"', '"te_cmd", "flap_cmd"'),
        "key controller.outputs: unknown plant command input 'flap_cmd': choose from te_cmd, us_cmd, ls_cmd",
    ),
    (('"te_cmd", "us_cmd"', '"te_cmd", "eta"'), "key controller.outputs: unknown plant command input 'eta'"),
    (('"te_cmd", "us_cmd"', '"te_cmd", "te_cmd"'), "key controller.outputs: te_cmd given more than once"),
    (("[-8.0, 3.0], [-3.0, -8.0]", "[-8.0, nan], [-3.0, -8.0]"), "key controller.A: entry (1, 2) is not finite"),
    (("[1.0, -0.5, 2.0]", "[1.0, inf, 2.0]"), "key controller.B: entry (1, 2) is not finite"),
    (("[-0.04, 0.01]", '[-0.04, "x"]'), "key controller.C: entry (1, 2) is not a number"),
    (("[-0.04, 0.01]", "[-0.04, true]"), "key controller.C: entry (1, 2) is not a number"),
    (("[[-0.04, 0.01], [0.02, 0.03]]", "[[-0.04, 0.01], [0.02]]"), "key controller.C: rows of different lengths"),
    (
        ("D = [", "dt = -0.01\nD = ["),
        "key controller.dt: must be zero (continuous) or a positive sample period in s, got -0.01",
    ),
    (("D = [", "dt = 0.01\ndelay_samples = 1.5\nD = ["), "key controller.delay_samples: must be a whole number"),
    (
        ("D = [", "delay_samples = 1\nD = ["),
        "key controller.delay_samples: a delay in samples needs a digital controller",
    ),
    (("D = [", "dt = nan\nD = ["), "key controller.dt: must be finite"),
    (
        ("D = [", "dt = 1e308\nD = ["),
        "key controller.dt: 1e+308 is outside the sample period range 1e-06 to 1 s (or 0 for a continuous controller)",
    ),
    (("D = [", "dt = 1e-300\nD = ["), "1e-300 is outside the sample period range 1e-06 to 1 s"),
    (("D = [", "dt = 0.01\ndelay_samples = 100000\nD = ["), "delay_samples: 100000 is outside the computational"),
    (
        ("[-8.0, 3.0], [-3.0, -8.0]", "[-8.0, 3.0], [-3.0, -1e308]"),
        "key controller.A: entry (2, 2): -1e+308 is outside",
    ),
    (("[-0.01, 0.004, 0.05]", "[-0.01, 2e8, 0.05]"), "controller.D: entry (1, 2): 2e+08 is outside the controller"),
    (("D = [[-0.01, 0.004, 0.05], [0.002, -0.003, 0.0]]\n", ""), "missing key controller.D"),
    (('inputs = ["tei", "teo", "pitch"]\n', ""), "missing key controller.inputs"),
    (("D = [", "sample_time = 0.01\nD = ["), "unknown key controller.sample_time"),
    (("[controller]", "[controler]"), "unknown key 'controler'"),
    (("[controller]", "[design]"), "missing table [controller]"),
    (("A = [[", "A = [[[["), "not valid TOML"),
    (('inputs = ["tei", "teo", "pitch"]', "inputs = []"), "key controller.inputs: must name at least one signal"),
    (('inputs = ["tei", "teo", "pitch"]', 'inputs = "tei"'), "key controller.inputs: must be a list of signal names"),
]


@pytest.mark.parametrize("change, message", BAD, ids=[m for _, m in BAD])
def test_bad_toml_is_refused_naming_file_and_key(model, tmp_path, change, message):
    old, new = change
    assert old in GOOD
    path = tmp_path / "bad.toml"
    path.write_text(GOOD.replace(old, new, 1))
    with pytest.raises(InputError) as error:
        load_controller(path, model)
    text = str(error.value)
    assert str(path) in text and message in text, text
    assert "\n" not in text


@pytest.mark.parametrize(
    "fields, message",
    [
        ({"B": np.ones((3, 3))}, "key B: must be 2 x 3"),
        ({"A": np.array([[np.nan, 0.0], [0.0, 1.0]])}, "key A: entry (1, 1) is not finite"),
        ({"inputs": np.array(["tei", "nope", "pitch"], dtype=object)}, "key inputs: unknown plant output 'nope'"),
        ({"dt": -1.0}, "key dt: must be zero"),
        ({"D": None}, "missing key D"),
        ({"dt": np.inf}, "key dt: must be finite, got inf"),  # (not np.float64(inf), found by review)
        # found by a MATLAB user's review: what MATLAB gives, said in MATLAB's terms
        ({"dt": -1.0}, "(MATLAB's Ts = -1, a sample period left unspecified: give it)"),
        ({"inputs": np.array(["tei,teo", "pitch"], dtype=object)}, "key inputs: 'tei,teo' is not one signal name"),
        ({"dt": np.array([[np.array([[0.005]])]], dtype=object)}, "key dt: must be one number, got a cell array"),
        ({"C": np.ones((2, 2)) * (1 + 1j)}, "key C: must hold real numbers, got complex ones"),
        ({"D": sparse_zeros((2, 3))}, "key D: a sparse matrix: save it full (full(D))"),
        # a whole workspace saved (found by review): said how to save the controller alone
        ({"Ts": 0.005}, "variable Ts is not a controller field: save only the controller's variables"),
        # (found by review: both read as "missing key inputs")
        ({"controller": np.array([[3.0]])}, "variable controller must be one struct of the controller's fields, got"),
        (
            {"controller": np.array([[{"inputs": "tei"}]], dtype=object)},
            "variable controller must be one struct of the controller's fields, got a cell array",
        ),
    ],
)
def test_bad_mat_is_refused_naming_file_and_key(model, tmp_path, fields, message):
    data = {
        "inputs": np.array(["tei", "teo", "pitch"], dtype=object),
        "outputs": np.array(["te_cmd", "us_cmd"], dtype=object),
        "A": np.eye(2), "B": np.ones((2, 3)), "C": np.ones((2, 2)), "D": np.zeros((2, 3)),
    } | fields  # fmt: skip
    data = {k: v for k, v in data.items() if v is not None}
    savemat(tmp_path / "bad.mat", data)
    with pytest.raises(InputError) as error:
        load_controller(tmp_path / "bad.mat", model)
    assert str(tmp_path / "bad.mat") in str(error.value) and message in str(error.value), str(error.value)


def test_a_mat_struct_takes_every_field(model, tmp_path):
    """Found by a MATLAB user's review: the digital matrices in the struct and dt = 0.005 beside
    it as a variable read as a continuous controller; such a variable is refused, others ignored."""
    struct = {
        "inputs": np.array(["tei"], dtype=object), "outputs": np.array(["te_cmd"], dtype=object),
        "A": np.array([[0.9]]), "B": np.array([[1.0]]), "C": np.array([[-0.004]]), "D": np.array([[-0.01]]),
    }  # fmt: skip
    savemat(tmp_path / "beside.mat", {"controller": struct, "dt": 0.005, "delay_samples": 1})
    with pytest.raises(InputError, match=r"variable dt beside the struct controller: give every field in the str"):
        load_controller(tmp_path / "beside.mat", model)
    savemat(tmp_path / "notes.mat", {"controller": struct | {"dt": 0.005}, "notes": "designed at 170 psf"})
    assert load_controller(tmp_path / "notes.mat", model).dt == 0.005


def test_other_files_are_refused(model, tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_controller(tmp_path / "none.toml", model)
    (tmp_path / "k.json").write_text("{}")
    with pytest.raises(InputError, match=r"must end in \.toml or \.mat"):
        load_controller(tmp_path / "k.json", model)
    (tmp_path / "k.mat").write_bytes(b"not a mat file")
    with pytest.raises(InputError, match=r"not a readable v4-v7 MAT-file \(.*\); save it with save\('-v7', \.\.\.\)"):
        load_controller(tmp_path / "k.mat", model)


@pytest.mark.parametrize(
    ("head", "kind"),
    [
        # MATLAB v7.3: a 512-byte MAT header, then HDF5
        (b"MATLAB 7.3 MAT-file, Platform: GLNXA64".ljust(512, b" ") + b"\x89HDF\r\n\x1a\n", "an HDF5 file"),
        (b"\x89HDF\r\n\x1a\n" + bytes(600), "an HDF5 file (MATLAB v7.3, or Octave's -hdf5)"),  # Octave's -hdf5
        (b"# Created by Octave 8.4.0\n# name: controller\n# type: scalar struct\n", "an Octave text file"),
        (b"\x1f\x8b\x08\x00" + bytes(200), "a gzip-compressed file (Octave's -zip)"),  # (scipy said "Mat 4 mopt")
    ],
)
def test_mat_formats_bact_does_not_read_are_named(model, tmp_path, head, kind):
    """Not scipy's hint (h5py) nor 'Unknown mat file type, version 0, 0': what the file is, and how to save it."""
    (tmp_path / "k.mat").write_bytes(head)
    with pytest.raises(InputError) as error:
        load_controller(tmp_path / "k.mat", model)
    message = str(error.value)
    assert kind in message and "which bact does not read: save it as a v7 MAT-file" in message, message


def test_python_control_timebases_and_python_paths(model, tmp_path):
    """python-control gives a static gain dt = None (unspecified: continuous here) and a
    discrete system of unknown period dt = True (refused: no period); the Python API's
    file errors name the path once (it was 'k.txt k.txt: ...', found by review)."""
    import control

    static = control.ss([], [], [], [[-0.02]])
    assert static.dt is None
    K = make_controller(["tei"], ["te_cmd"], static.A, static.B, static.C, static.D, dt=static.dt)
    assert K.dt == 0.0
    with pytest.raises(InputError, match=r"^controller: key controller\.dt: a digital controller needs its sample"):
        make_controller(["tei"], ["te_cmd"], [], [], [], [[-0.02]], dt=True)
    with pytest.raises(InputError) as refused:
        write_controller(K, tmp_path / "k.txt")
    assert str(refused.value) == f"path {tmp_path / 'k.txt'}: the file name must end in .toml or .mat"


@pytest.mark.parametrize(
    "A, B, C, message",
    [
        ("[[]]", "[]", "[]", "key controller.A: an empty 1 x 0 matrix; a static gain's is 0 x 0, or [] in TOML"),
        ("[]", "[[]]", "[]", "key controller.B: an empty 1 x 0 matrix; a static gain's is 0 x 2, or [] in TOML"),
        ("[]", "[]", "[[], []]", "key controller.C: an empty 2 x 0 matrix; a static gain's is 1 x 0, or [] in TOML"),
    ],
)
def test_a_static_gain_of_wrongly_shaped_empty_matrices_is_refused(model, tmp_path, A, B, C, message):
    """A = [[]] is 1 x 0, not the empty square a static gain has; it was read as one (found by review).
    The shapes MATLAB gives a static gain's B and C (0 x inputs, outputs x 0) stand, and so does
    C = [[]] for one output, which is its shape."""
    text = (
        f'[controller]\ninputs = ["tei", "teo"]\noutputs = ["te_cmd"]\nA = {A}\nB = {B}\nC = {C}\nD = [[0.01, 0.0]]\n'
    )
    path = tmp_path / "gain.toml"
    path.write_text(text)
    with pytest.raises(InputError) as error:
        load_controller(path, model)
    assert str(error.value) == f"{path}: {message}"
    path.write_text(text.replace(f"A = {A}", "A = []").replace(f"B = {B}", "B = []").replace(f"C = {C}", "C = [[]]"))
    assert load_controller(path, model).order == 0
