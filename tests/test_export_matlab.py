"""The MATLAB/Octave export, run by GNU Octave: the generated functions of
``generated/matlab`` against the Python generated module at 20 random
conditions and parameter sets, their eigenvalues against the hand-coded
model, the names, the parameters, the input checks and the language (no
Octave-only syntax). All Octave work of the paper's model runs in one
``octave-cli`` process (the ``octave_results`` fixture)."""

import dataclasses
import re
import shutil
import subprocess
import textwrap
import tomllib
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from scipy.optimize import linear_sum_assignment

import hand_reference
from bact_symbolic.derivation import generate
from bact_symbolic.export.mat import write_mat
from bact_symbolic.model import Model
from bact_symbolic.parameters import TURBULENCE_COLUMNS, TurbulenceRow
from conftest import random_parameters

MATLAB_DIR = generate.default_output_dir() / generate.MATLAB_FOLDER
#: The shipped system's name and title, as its system file gives them (the headers name the system).
_SYSTEM = tomllib.loads((Path(__file__).resolve().parents[1] / "derivation" / "bact-system.toml").read_text())["system"]
SYSTEM_LINE = f"{_SYSTEM['name']}: {_SYSTEM['title']}"
FILES = ("bact_state_space.m", "bact_second_order.m", "bact_parameters.m", "bact_signal_names.m", "Contents.m")
CASES = 20
#: Speeds half-way between Table 4's reference speeds (ties go to the lower
#: speed), on a reference speed, and beyond the table at both ends.
SPEEDS_FPS = (150.0, 250.0, 350.0, 300.0, 60.0, 520.0)
HAND_Q_PSF = (0.0, 50.0, 100.0, 150.0, 200.0)
RTOL = 1e-12
#: Entries that are zero up to rounding (e.g. at q = 0, where the solve leaves
#: 1e-20 for an exact 0) are compared to this fraction of their row's largest.
ROUNDOFF = 1e-15


# ---------------------------------------------------------------- running Octave


def octave_cli() -> str:
    """The octave-cli executable; a developer without it gets a failure naming the package."""
    path = shutil.which("octave-cli")
    if path is None:
        pytest.fail(
            "GNU Octave is needed to test the MATLAB export and octave-cli was not found: "
            "install the Debian package `octave` (sudo apt-get install --no-install-recommends octave)",
            pytrace=False,
        )
    return path


def run_octave(script: str, work: Path) -> None:
    """Run a script in one octave-cli process; fail with its output if it fails."""
    path = work / "run_case.m"
    path.write_text(textwrap.dedent(script), encoding="utf-8")
    command = [octave_cli(), "--norc", "--quiet", "--no-history", "--no-window-system", str(path)]
    result = subprocess.run(command, cwd=work, capture_output=True, text=True, timeout=600, check=False)
    if result.returncode != 0:
        pytest.fail(f"octave-cli failed ({result.returncode}):\n{result.stdout}\n{result.stderr}", pytrace=False)


PARSE_STRICT = """
    % Parse every exported file with Octave's language extensions as errors:
    % what only Octave accepts (#, !=, ++, "...", endfunction, ...) fails here.
    % (Paths first: Octave's own fullfile and dir use extensions.)
    files = dir(fullfile(folder, '*.m'));
    paths = cellfun(@(name) fullfile(folder, name), {files.name}, 'UniformOutput', false);
    parsed = {};
    state = warning('query', 'Octave:language-extension');
    warning('error', 'Octave:language-extension');
    for index = 1:numel(paths)
        __parse_file__(paths{index});
        parsed{end + 1} = files(index).name;
    end
    warning(state);
"""


def readme_example() -> str:
    """The README's MATLAB example, on one line, as Octave runs it: with the control
    package (Debian's octave-control, which .ci/run installs) loaded for the ``ss``
    lines, and without the lines the README marks "MATLAB only"."""
    text = (Path(generate.__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    block = text.split("```matlab\n", 1)[1].split("```", 1)[0]
    lines = [line.split("%", 1) for line in block.splitlines()]
    kept = [code.strip() for code, *comment in lines if code.strip() and "MATLAB only" not in "".join(comment)]
    assert kept[0] == "addpath('generated/matlab')", kept[0]
    assert any(line.startswith("sys = ss(") for line in kept), kept
    return " ".join(f"{line};" if not line.endswith(";") else line for line in ["pkg load control", *kept[1:]])


def random_cases(model: Model) -> list[tuple[float, float, Model]]:
    """20 conditions, each with its own parameter set: every scalar and every
    Table 4 entry scaled at random (reference speeds kept)."""
    rng = np.random.default_rng(20240612)
    base = model.parameters
    cases = []
    for index in range(CASES):
        values = random_parameters(base.scalars(), seed=1000 + index)
        rows = tuple(
            TurbulenceRow(
                row.reference_speed_fps, *(getattr(row, n) * rng.uniform(0.5, 1.5) for n in TURBULENCE_COLUMNS)
            )
            for row in base.turbulence
        )
        parameters = dataclasses.replace(base.replace(**values), turbulence=rows)
        speed = SPEEDS_FPS[index] if index < len(SPEEDS_FPS) else float(rng.uniform(80.0, 500.0))
        cases.append((float(rng.uniform(0.0, 250.0)), speed, Model(parameters, model.module)))
    return cases


def case_inputs(cases) -> dict:
    scalars = list(cases[0][2].parameters.scalars())
    return {
        "q": np.array([q for q, _, _ in cases]),
        "velocity": np.array([v for _, v, _ in cases]),
        "names": np.array(scalars, dtype=object),
        "values": np.array([[m.parameters.scalars()[n] for n in scalars] for _, _, m in cases]),
        "columns": np.array(TURBULENCE_COLUMNS, dtype=object),
        "table": np.array(
            [[[getattr(r, n) for r in m.parameters.turbulence] for n in TURBULENCE_COLUMNS] for *_, m in cases]
        ),
        "hand_q": np.array(HAND_Q_PSF),
    }


@pytest.fixture(scope="module")
def octave_results(tmp_path_factory, model):
    """Everything the paper model's tests need from Octave, in one process."""
    work = tmp_path_factory.mktemp("octave")
    cases = random_cases(model)
    scipy.io.savemat(work / "cases.mat", case_inputs(cases))
    write_mat(model, np.array(HAND_Q_PSF), 400.0, work / "export.mat")
    run_octave(
        f"""
        folder = '{MATLAB_DIR}';
        {PARSE_STRICT}
        addpath(folder);
        data = load('cases.mat');
        count = numel(data.q);
        cases = struct();
        for c = 1:count
            p = bact_parameters();
            for i = 1:numel(data.names)
                p.(strtrim(data.names{{i}})) = data.values(c, i);
            end
            for i = 1:numel(data.columns)
                p.turbulence.(strtrim(data.columns{{i}})) = reshape(data.table(c, i, :), 1, []);
            end
            [A, B, C, D] = bact_state_space(data.q(c), data.velocity(c), p);
            cases.A(:, :, c) = A;
            cases.B(:, :, c) = B;
            cases.C(:, :, c) = C;
            cases.D(:, :, c) = D;
            M = bact_second_order(data.q(c), data.velocity(c), p);
            fields = fieldnames(M);
            for i = 1:numel(fields)
                cases.(['eq18_' fields{{i}}])(:, :, c) = M.(fields{{i}});
            end
        end
        batch = struct();
        [batch.A, batch.B, batch.C, batch.D] = bact_state_space(data.q, data.velocity);
        M = bact_second_order(data.q, 400);
        batch.eq18_fields = fieldnames(M);
        batch.M_a = M.M_a;
        [A, B, C, D] = bact_state_space(data.hand_q, 400);
        eigenvalues = zeros(size(A, 1), numel(data.hand_q));
        for k = 1:numel(data.hand_q)
            eigenvalues(:, k) = eig(A(:, :, k));
        end
        exported = load('export.mat');
        mat_difference = max(abs(exported.A(:) - A(:))) / max(abs(A(:)));
        names = bact_signal_names();
        [defaults, units] = bact_parameters();
        % calls that must be refused, each in one line; an anonymous function keeps the p it was made with
        calls = {{}};
        bad = {{{{-1, 400}}, {{100, 0}}, {{[1, 2, 3], [400, 300]}}, {{NaN, 400}}, {{'100', 400}}}};
        for i = 1:numel(bad)
            calls{{end + 1}} = @() bact_state_space(bad{{i}}{{:}});
        end
        p = rmfield(bact_parameters(), 'K_h');
        calls{{end + 1}} = @() bact_second_order(100, 400, p);
        p = bact_parameters();
        p.zeta_h = [1, 2];
        calls{{end + 1}} = @() bact_state_space(100, 400, p);
        p = bact_parameters();
        p.turbulence.alpha_t = p.turbulence.alpha_t(1:2);
        calls{{end + 1}} = @() bact_state_space(100, 400, p);
        % a misspelt field, a Table 4 value given as a scalar, a misspelt column: refused, not ignored
        misspelt = {{{{'Ktheta', 3300}}, {{'alpha_t', 0.2}}, {{'V_ref', 300}}}};
        for i = 1:numel(misspelt)
            p = bact_parameters();
            p.(misspelt{{i}}{{1}}) = misspelt{{i}}{{2}};
            calls{{end + 1}} = @() bact_state_space(100, 400, p);
        end
        p = bact_parameters();
        p.turbulence.alpha = p.turbulence.alpha_t;
        calls{{end + 1}} = @() bact_second_order(100, 400, p);
        % no finite answer (the turbulence filter's 1/gamma_p; an overflowing area), a singular mass
        p = bact_parameters();
        p.turbulence.gamma_p(:) = 0;
        calls{{end + 1}} = @() bact_state_space([100, 125], 400, p);
        p = bact_parameters();
        p.S = 1e307;
        calls{{end + 1}} = @() bact_second_order(100, 400, p);
        p = bact_parameters();
        p.m = p.s_htheta^2 / p.I_theta;
        calls{{end + 1}} = @() bact_state_space(0, 400, p);
        calls{{end + 1}} = @() bact_state_space();
        calls{{end + 1}} = @() bact_state_space(125);
        calls{{end + 1}} = @() bact_second_order(125, true);
        p = bact_parameters();
        p.S = 1e307;
        calls{{end + 1}} = @() bact_state_space(100, 400, p);
        p = bact_parameters();
        p.turbulence.L_t(2) = -p.turbulence.L_t(2);
        calls{{end + 1}} = @() bact_state_space(100, 400, p);
        % an integer-typed value is taken as the double it holds (integer arithmetic would round)
        p = bact_parameters();
        p.K_theta = int32(p.K_theta);
        integer_difference = max(abs(reshape(bact_state_space(125, 400, p) - bact_state_space(125, 400), [], 1)));
        messages = {{}};
        for i = 1:numel(calls)
            try
                calls{{i}}();
                messages{{end + 1}} = 'no error';
            catch err
                messages{{end + 1}} = err.message;
            end
        end
        try
            {readme_example()}
            readme = 'ok';
        catch err
            readme = err.message;
        end
        save('-v7', 'results.mat', 'parsed', 'cases', 'batch', 'eigenvalues', 'mat_difference', 'names', ...
            'defaults', 'units', 'messages', 'readme', 'integer_difference');
        """,
        work,
    )
    results = scipy.io.loadmat(work / "results.mat", simplify_cells=True)
    return results, cases


def _condition(array, shape: tuple[int, ...]) -> np.ndarray:
    """Octave's r × c × k as k × r × c (``shape``); loadmat squeezed the singleton axes."""
    return np.moveaxis(np.asarray(array, dtype=float), -1, 0).reshape(shape)


def assert_matches(actual, desired, message: str = "") -> None:
    """Equal to 1e-12 relative, entry by entry; an entry at rounding level
    (below 1e-15 of its row's largest) to that level."""
    actual, desired = np.asarray(actual), np.asarray(desired)
    assert actual.shape == desired.shape, (message, actual.shape, desired.shape)
    row_scale = np.max(np.abs(desired), axis=-1, keepdims=True) if desired.shape[-1] else 0.0
    bound = RTOL * np.abs(desired) + ROUNDOFF * row_scale
    excess = np.abs(actual - desired) > bound
    assert not excess.any(), f"{message}: {np.argwhere(excess)[:5]} {actual[excess][:5]} vs {desired[excess][:5]}"


def _strings(cell) -> list[str]:
    """A loaded cell array of character vectors ('' comes back as an empty array)."""
    return [item if isinstance(item, str) else "" for item in cell]


# ---------------------------------------------------------------- against the Python model


def test_every_file_parses_without_octave_extensions(octave_results):
    results, _ = octave_results
    assert sorted(results["parsed"]) == sorted(FILES)


@pytest.mark.parametrize("matrix", ["A", "B", "C", "D"])
def test_state_space_matches_python_at_random_conditions(octave_results, matrix):
    results, cases = octave_results
    for index, (q, velocity, model) in enumerate(cases):
        expected = getattr(model.matrices(q, velocity), matrix)
        octave = _condition(results["cases"][matrix], (CASES, *expected.shape))
        assert_matches(octave[index], expected, f"case {index}")


def test_turbulence_column_chosen_by_speed_as_in_python(octave_results):
    """Ties (half-way speeds) and ends of the table: B's turbulence column is
    the one of the Table 4 column Python picks, and no other's."""
    results, cases = octave_results
    for index in range(len(SPEEDS_FPS)):
        q, velocity, model = cases[index]
        octave = _condition(results["cases"]["B"], (CASES, *model.matrices(q, velocity).B.shape))
        for reference in (row.reference_speed_fps for row in model.parameters.turbulence):
            other = model.matrices(q, velocity, reference_speed_fps=reference).B
            same = np.allclose(octave[index], other, rtol=RTOL, atol=0)
            chosen = model.parameters.turbulence_row(velocity).reference_speed_fps
            assert same == (reference == chosen), (velocity, reference)


def test_second_order_matches_python_at_random_conditions(octave_results):
    results, cases = octave_results
    for index, (q, velocity, model) in enumerate(cases):
        expected = model.second_order(q, velocity)
        for name, value in expected.items():
            octave = _condition(results["cases"][f"eq18_{name}"], (CASES, *value.shape))[index]
            assert_matches(octave, value, f"{name}, case {index}")


def test_vector_conditions_with_default_parameters(octave_results, model):
    results, cases = octave_results
    q = np.array([c[0] for c in cases])
    velocity = np.array([c[1] for c in cases])
    expected = model.matrices(q, velocity)
    for matrix in "ABCD":
        reference = getattr(expected, matrix)
        assert_matches(_condition(results["batch"][matrix], reference.shape), reference)
    assert list(results["batch"]["eq18_fields"]) == list(model.module.EQ18_NAMES)
    M_a = model.second_order(q, 400.0)["M_a"]
    assert_matches(_condition(results["batch"]["M_a"], M_a.shape), M_a)


def test_eigenvalues_match_the_hand_model(octave_results, paper_parameters):
    """Octave's eig of the exported A against the hand-coded model (Eqs 22-25),
    to 1e-9. The Eq 24 filter's double pole is defective: any computation
    scatters its pair by about sqrt(eps) |lambda| (numpy on the hand matrix
    too), so that pair is compared by its mean (well conditioned) to 1e-9 and
    each member to 1e-6."""
    results, _ = octave_results
    eigenvalues = np.asarray(results["eigenvalues"])
    for k, q in enumerate(HAND_Q_PSF):
        expected = np.linalg.eigvals(hand_reference.state_space(paper_parameters, q, 400.0)[0])
        found = eigenvalues[:, k]
        distance = np.abs(found[:, None] - expected[None, :])
        rows, cols = linear_sum_assignment(distance)
        found, expected = found[rows], expected[cols]
        scale = np.maximum(np.abs(expected), 1.0)
        double = np.array([np.sum(np.abs(expected - e) < 1e-5 * abs(e)) == 2 for e in expected])
        assert np.count_nonzero(double) == 2, "the turbulence filter's double pole"
        simple = ~double
        assert np.all(np.abs(found - expected)[simple] <= 1e-9 * scale[simple]), q
        assert abs(found[double].mean() - expected[double].mean()) <= 1e-9 * scale[double][0], q
        assert np.all(np.abs(found - expected)[double] <= 1e-6 * scale[double]), q


def test_octave_reads_the_mat_export(octave_results):
    """The .mat of `bact export mat` holds what bact_state_space computes."""
    results, _ = octave_results
    assert results["mat_difference"] <= RTOL


def test_signal_names_and_units(octave_results, model):
    names = {key: _strings(value) for key, value in octave_results[0]["names"].items()}
    assert list(names["states"]) == list(model.state_names)
    assert list(names["inputs"]) == list(model.input_names)
    assert list(names["outputs"]) == list(model.output_names)
    assert list(names["output_units"]) == [model.output_units[n] for n in model.output_names]
    assert list(names["coordinates"]) == list(model.coordinate_names)
    assert list(names["surfaces"]) == [f"delta_{j}" for j in model.surface_names]
    # Units written out by hand for the paper's 12 states (the filter states have none).
    assert list(names["state_units"]) == [
        "ft/s", "rad/s", "ft", "rad", "rad", "rad/s", "rad", "rad/s", "rad", "rad/s", "", "",
    ]  # fmt: skip
    assert list(names["input_units"]) == ["rad", "rad", "rad", "-"]


def test_parameters_struct_holds_tables_1_to_5(octave_results, model):
    results, _ = octave_results
    defaults, units = results["defaults"], results["units"]
    scalars = model.parameters.scalars()
    assert {k: v for k, v in defaults.items() if k != "turbulence"} == scalars
    table = defaults["turbulence"]
    rows = model.parameters.turbulence
    assert list(table["reference_speed_fps"]) == [r.reference_speed_fps for r in rows]
    for name in TURBULENCE_COLUMNS:
        assert list(table[name]) == [getattr(r, name) for r in rows]
    module_units = model.module.PARAMETER_UNITS
    assert {k: v for k, v in units.items() if k != "turbulence"} == {n: module_units[n] for n in scalars}
    assert units["turbulence"]["alpha_t"] == module_units["alpha_t"]


def test_readme_example_runs(octave_results):
    assert octave_results[0]["readme"] == "ok"


def test_bad_input_gets_a_clear_error(octave_results):
    messages = octave_results[0]["messages"]
    assert len(messages) == 20 and "no error" not in messages
    assert "q_psf must be finite and zero or positive" in messages[0]
    assert "velocity_fps must be finite and positive" in messages[1]
    assert "q_psf has 3 conditions and velocity_fps 2" in messages[2]
    assert "q_psf must be finite" in messages[3]
    assert messages[4] == "bact_state_space: q_psf must be numbers (psf), got a char"
    assert messages[5].startswith("bact_second_order: params lacks the field(s) K_h")
    assert "params.zeta_h must be a finite real number" in messages[6]
    assert "the fields of params.turbulence must have one length" in messages[7]
    assert messages[8] == "bact_state_space: params has the field(s) Ktheta, which the model does not read"
    table = "(the Table 4 values are columns of params.turbulence, one per reference speed)"
    assert messages[9].endswith(f"params has the field(s) alpha_t, which the model does not read {table}")
    assert messages[10].endswith(f"params has the field(s) V_ref, which the model does not read {table}")
    assert messages[11] == "bact_second_order: params.turbulence has the field(s) alpha, which the model does not read"
    # a parameter the model declares positive is refused by name (as the Python model refuses it)
    assert messages[12] == "bact_state_space: params.turbulence.gamma_p must be positive"
    assert messages[19] == "bact_state_space: params.turbulence.L_t must be positive"
    assert messages[18].startswith("bact_state_space: A(") and "is not finite" in messages[18]
    assert messages[13].startswith("bact_second_order: ") and "is not finite" in messages[13]
    assert messages[14].startswith("bact_state_space: the mass matrix is singular at q_psf = 0")
    # too few arguments name the function (narginchk's "not enough input arguments" did not)
    assert (
        messages[15]
        == messages[16]
        == ("bact_state_space: give Q_PSF and VELOCITY_FPS, and PARAMS if not the defaults (help bact_state_space)")
    )
    assert messages[17] == "bact_second_order: velocity_fps must be numbers (fps), got a logical"


def test_an_integer_typed_parameter_is_its_double(octave_results):
    """int32(3000) for K_theta gives the matrices of 3000.0 (found by review: Octave's integer
    arithmetic rounded the intermediate results, and A(2, 4) moved by 0.14)."""
    assert octave_results[0]["integer_difference"] == 0.0


# ---------------------------------------------------------------- the files themselves


def test_generated_matlab_files_have_header():
    assert sorted(p.name for p in MATLAB_DIR.glob("*.m")) == sorted(FILES)
    for name in FILES:
        lines = (MATLAB_DIR / name).read_text().splitlines()
        assert lines[0].startswith("function " if name != "Contents.m" else "% "), name
        header = [i for i, line in enumerate(lines) if line.startswith("% Generated by bact_symbolic")]
        assert len(header) == 1 and "Do not edit by hand" in lines[header[0] + 3], name
        assert f"templates/matlab/{name}.jinja" in lines[header[0] + 1], name
        assert lines[header[0] + 2] == f"% for the system {SYSTEM_LINE}.", name


def _code(line: str) -> str:
    """A MATLAB line without its comment and the text of its strings."""
    out, quoted, previous = [], False, " "
    for char in line:
        if quoted:
            if char == "'":
                quoted = False
            continue
        if char == "%":
            break
        if char == "'" and not (previous.isalnum() or previous in "_)]}.'"):
            quoted = True
            out.append("''")
        else:
            out.append(char)
        previous = char
    return "".join(out)


OCTAVE_ONLY = re.compile(
    r'#|!|"|\*\*|\+\+|--|\+=|-=|\*=|/=|\bend(function|if|for|while|switch|_try_catch|_unwind_protect)\b'
    r"|\bunwind_protect\b|\b(printf|puts|fputs|fdisp|columns|rows|numfields|ifelse|merge)\s*\("
)


def test_generated_code_uses_no_octave_only_syntax():
    """A second, static check (Octave does not flag every extension): no
    #, !, !=, double quotes, **, ++, +=, endfunction-style keywords or
    Octave-only functions in the code (comments and strings aside)."""
    for name in FILES:
        for number, line in enumerate((MATLAB_DIR / name).read_text().splitlines(), start=1):
            code = _code(line)
            assert not OCTAVE_ONLY.search(code), f"{name}:{number}: {line}"
            assert "\t" not in line, f"{name}:{number}: tab"


def test_comment_scanner_sees_code():
    assert _code("x = a'; % note") == "x = a'; "
    assert _code("error('bact: %s', x); y != 2") == "error('', x); y != 2"
    assert OCTAVE_ONLY.search(_code("y = x ** 2;")) and not OCTAVE_ONLY.search(_code("s = 'a # b';"))


def test_mass_rows_are_solved_numerically():
    """The mass block is solved with backslash, not inverted symbolically."""
    text = (MATLAB_DIR / "bact_state_space.m").read_text()
    assert "solution = mass \\ [F(1:2, :), G(1:2, :)];" in text
    assert "inv(" not in text


# ---------------------------------------------------------------- any generated model


MODE_AND_LAG = {
    "mode_frequency_hz": 9.0, "mode_damping_ratio": 0.02, "mode_mass": 0.8,
    "mode_phi_h": 0.3, "mode_phi_theta": -0.2, "mode_phi_h_inboard": 0.2, "mode_phi_theta_inboard": 0.1,
    "mode_phi_h_outboard": 0.5, "mode_phi_theta_outboard": -0.3, "lag_amplitude_1": 0.165, "lag_pole_1": 0.0455,
}  # fmt: skip
#: Augmentations, the values exported with them, and values changed in Octave.
AUGMENTED = {
    "delay": ((("time_delay", {"order": 2}),), {"delay_s": 0.012}, {"delay_s": 0.003}),
    "mode_and_lag": (
        (("structural_mode", {}), ("circulatory_lags", {"count": 1})),
        MODE_AND_LAG,
        {"mode_frequency_hz": 12.0, "lag_amplitude_1": 0.3},
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(AUGMENTED))
def test_augmented_derivation_runs_in_octave(case, tmp_path, model):
    """The renderer is generic: an augmented derivation (more states, a third
    coordinate, its own parameters) exported and run in Octave agrees with its
    generated Python module, with the exported values and with changed ones."""
    from bact_symbolic.derivation.augmentations import spec
    from bact_symbolic.derivation.bact import derive
    from bact_symbolic.export.matlab import parameter_values, render_matlab

    specs, extra, changed = AUGMENTED[case]
    d = derive(augmentations=tuple(spec(name, **options) for name, options in specs), nonlinear=False)
    folder = tmp_path / "matlab"
    files = render_matlab(d, parameter_values(d, model.parameters, extra))
    # the augmentations' descriptions (Padé, ξ) in ASCII: older MATLAB reads .m files in the system encoding
    assert all(text.isascii() for text in files.values())
    generate.write_files(files, folder)
    module = generate.module_from_source(generate.render_linear(d), f"bact_linear_{case}")
    python = Model(generate.known_values(d).replace(**extra), module)
    q, velocity = np.array([0.0, 60.0, 120.0, 150.0]), np.array([150.0, 250.0, 380.0, 400.0])
    scipy.io.savemat(tmp_path / "conditions.mat", {"q": q, "velocity": velocity})
    settings = "\n".join(f"p.{name} = {value!r};" for name, value in changed.items())
    run_octave(
        f"""
        folder = '{folder}';
        {PARSE_STRICT}
        addpath(folder);
        data = load('conditions.mat');
        out = struct();
        [out.A, out.B, out.C, out.D] = bact_state_space(data.q, data.velocity);
        p = bact_parameters();
        {settings}
        changed = struct();
        [changed.A, changed.B, changed.C, changed.D] = bact_state_space(data.q, data.velocity, p);
        M = bact_second_order(data.q, data.velocity, p);
        names = bact_signal_names();
        defaults = bact_parameters();
        save('-v7', 'results.mat', 'parsed', 'out', 'changed', 'M', 'names', 'defaults');
        """,
        tmp_path,
    )
    results = scipy.io.loadmat(tmp_path / "results.mat", simplify_cells=True)
    assert sorted(results["parsed"]) == sorted(FILES)
    expected, other = python.matrices(q, velocity), python.with_parameters(**changed)
    for matrix in "ABCD":
        reference = getattr(expected, matrix)
        assert_matches(_condition(results["out"][matrix], reference.shape), reference)
        reference = getattr(other.matrices(q, velocity), matrix)
        assert_matches(_condition(results["changed"][matrix], reference.shape), reference)
    for name, value in other.second_order(q, velocity).items():
        assert_matches(_condition(results["M"][name], value.shape), value, name)
    names = {key: _strings(value) for key, value in results["names"].items()}
    assert names["states"] == list(module.STATE_NAMES) and len(names["state_units"]) == len(module.STATE_NAMES)
    assert names["coordinates"] == list(module.COORDINATE_NAMES)
    assert all(results["defaults"][name] == value for name, value in extra.items())


def test_descriptions_are_spelled_in_ascii():
    from bact_symbolic.export.matlab import ascii_text

    assert ascii_text("Padé of order 2, per unit ξ") == "Pade of order 2, per unit xi"
    assert ascii_text("ẋ_i = −b_i x_i; θ̇, Θ, ∂Q/∂α, 2π f_ξ, Tables 1–5, ft²") == (
        "x_dot_i = -b_i x_i; theta_dot, Theta, dQ/dalpha, 2pi f_xi, Tables 1-5, ft^2"
    )
    assert ascii_text("∫") == "<integral>" and ascii_text("plain") == "plain"


def test_a_table_4_value_set_on_the_export_holds_at_every_speed(tmp_path, capsys):
    """``bact export matlab --set alpha_t=...`` fills every column of
    params.turbulence, as the override does in Python at any speed."""
    from bact_symbolic import cli, load_model

    folder = tmp_path / "matlab"
    overrides = {"alpha_t": 0.2, "L_t": 3.0}
    sets = [arg for name, value in overrides.items() for arg in ("--set", f"{name}={value}")]
    assert cli.main(["export", "matlab", "--out", str(folder), *sets]) == 0, capsys.readouterr().err
    q, velocity = np.array([100.0, 100.0, 140.0]), np.array([300.0, 400.0, 500.0])
    scipy.io.savemat(tmp_path / "conditions.mat", {"q": q, "velocity": velocity})
    run_octave(
        f"""
        addpath('{folder}');
        data = load('conditions.mat');
        out = struct();
        [out.A, out.B, out.C, out.D] = bact_state_space(data.q, data.velocity);
        save('-v7', 'results.mat', 'out');
        """,
        tmp_path,
    )
    results = scipy.io.loadmat(tmp_path / "results.mat", simplify_cells=True)
    expected = load_model(overrides=overrides).matrices(q, velocity)
    default = load_model().matrices(q, velocity)
    for matrix in "ABCD":
        reference = getattr(expected, matrix)
        assert_matches(_condition(results["out"][matrix], reference.shape), reference, matrix)
    assert not np.allclose(expected.B, default.B), "the overrides change the turbulence input"
    # the folder says where its values come from (found by review: nothing recorded the --set values)
    text = (folder / "bact_parameters.m").read_text()
    assert "% The values: the model's, with --set alpha_t=0.2 --set L_t=3.0.\n" in text
    assert "The values:" not in (MATLAB_DIR / "bact_parameters.m").read_text()
