"""Every error path: bad input is a ValueError with the command line's message, a numerical
failure a ConvergenceError with its numbers, never a crash of the interpreter."""

import pytest

import hbcont

UNDAMPED = {
    "schema": "hbcont.model",
    "schema_version": 1,
    "dofs": ["x"],
    "mass": {"diagonal": [1.0]},
    "damping": {"diagonal": [0.0]},
    "stiffness": {"diagonal": [1.0]},
    "excitation": {"harmonics": [{"k": 1, "cos": {"x": 1.0}}]},
    "omega": {"min": 0.7, "max": 1.3},
}


@pytest.mark.parametrize(
    "call, flags",
    [
        (lambda: hbcont.branches(omega_min=-100), ["branches", "--omega-min", "-100"]),
        (lambda: hbcont.branches(omega_min=900, omega_max=600), ["branches", "--omega-min", "900", "--omega-max", "600"]),
        (lambda: hbcont.branches(max_period=3), ["branches", "--max-period", "3"]),
        (lambda: hbcont.branches(preset="fine"), ["branches", "--preset", "fine"]),
        (lambda: hbcont.branches(param="/nope", param_min=1, param_max=2, omega=500), ["branches", "--param", "/nope", "--param-min", "1", "--param-max", "2", "--omega", "500"]),
        (lambda: hbcont.solve(omega=0.0), ["solve", "--omega", "0.0"]),
        (lambda: hbcont.solve(omega=500.0, period=3), ["solve", "--omega", "500.0", "--period", "3"]),
        (lambda: hbcont.solve(omega=500.0, harmonics=1000000000, samples=3000000000), ["solve", "--omega", "500.0", "--harmonics", "1000000000", "--samples", "3000000000"]),
        (lambda: hbcont.simulate(omega=500.0, periods=0), None),
        (lambda: hbcont.sweep(step=-1.0), ["sweep", "--step", "-1.0"]),
    ],
)
def test_bad_options_raise_the_cli_message(cli, call, flags):
    with pytest.raises(ValueError) as e:
        call()
    message = str(e.value)
    assert message
    if flags is not None:
        r = cli(*flags, "--out", "/nonexistent/never-written", check=False) if flags[0] in ("branches", "sweep") else cli(*flags, check=False)
        assert r.returncode != 0
        # clap's messages carry usage lines; the first line is the CLI's message. The checks
        # of the library give the same words to both; a word clap parses (the preset) names
        # the option each way and gives the same reason after it.
        cli_message = r.stderr.strip().splitlines()[0].removeprefix("error: ")
        same_reason = message.split(": ", 1)[-1] == cli_message.split(": ", 1)[-1]
        assert message == cli_message or same_reason, (message, r.stderr)


def test_unknown_option_names_it_and_the_jobs_options():
    with pytest.raises(TypeError, match="unexpected keyword argument `omega_minimum`") as e:
        hbcont.branches(omega_minimum=500)
    assert "omega_min, " in str(e.value)
    with pytest.raises(TypeError, match="`omega` must be a number, not str"):
        hbcont.solve(omega="500")


def test_numpy_scalars_and_ints_are_numbers():
    import numpy as np

    a = hbcont.solve(omega=np.float64(700.0))
    b = hbcont.solve(omega=700, period=np.int64(1))
    c = hbcont.solve(omega=np.array(700.0))
    assert a.to_json() == b.to_json() == c.to_json()


@pytest.mark.parametrize(
    "model, pointer",
    [
        ({**UNDAMPED, "mass": {"diagonal": [1.0, 2.0]}}, "/mass/diagonal"),
        ({**UNDAMPED, "dofs": []}, "/dofs"),
        ({**UNDAMPED, "stiffness": {"diagonal": [float("nan")]}}, "/stiffness/diagonal/0"),
        ({**UNDAMPED, "elements": [{"type": "rubber_band"}]}, "/elements/0/type"),
        ({**UNDAMPED, "colour": "red"}, "colour"),
    ],
)
def test_bad_models_name_the_pointer(model, pointer):
    with pytest.raises(ValueError, match=pointer):
        hbcont.Model(model)


def test_bad_model_sources():
    with pytest.raises(ValueError, match="cannot read config"):
        hbcont.Model("no/such/model.json")
    with pytest.raises(ValueError, match="not both"):
        hbcont.Model("data/bearing.json", mass=[1.0])
    with pytest.raises(ValueError, match="matrix"):
        hbcont.Model(mass=[[[1.0]]])
    with pytest.raises(ValueError, match="a model is"):
        hbcont.Model(42)


def test_newton_failure_is_a_convergence_error():
    # Harmonic 2 of the undamped oscillator resonates at Omega = 0.5: the Jacobian is singular.
    with pytest.raises(hbcont.ConvergenceError, match=r"singular Jacobian at Omega = 0.5"):
        hbcont.solve(hbcont.Model(UNDAMPED), omega=0.5)
    assert issubclass(hbcont.ConvergenceError, RuntimeError)


def test_an_incomplete_diagram_warns_and_says_why():
    with pytest.warns(RuntimeWarning, match="no period-1 orbit followed"):
        d = hbcont.branches(hbcont.Model(UNDAMPED))
    assert not d.complete
    gaps = [p["gap"] for p in d.problems if "gap" in p]
    assert len(gaps) == 1 and gaps[0][0] < 1.0 < gaps[0][1]


def test_a_failing_progress_callback_does_not_abort_the_job(capfd):
    def bad(*_):
        raise RuntimeError("callback failed")

    d = hbcont.branches(omega_min=600, omega_max=650, progress=bad)
    assert d.complete
    assert "callback failed" in capfd.readouterr().err


@pytest.mark.parametrize("option", ["out", "plot", "config", "json"])
def test_file_options_are_the_clis(option):
    with pytest.raises(ValueError, match=f"option `{option}`"):
        hbcont.branches(**{option: "x"})


def test_a_tqdm_bar(monkeypatch):
    auto = pytest.importorskip("tqdm.auto")
    bars = []

    class Recording(auto.tqdm):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            bars.append(self)

    monkeypatch.setattr(auto, "tqdm", Recording)
    d = hbcont.branches(omega_min=600, omega_max=650, progress=True)
    assert d.complete
    assert len(bars) == 1
    # One tick per point followed, closed at the end.
    assert bars[0].n >= len(d.branches["p1"])


def test_keyboard_interrupt_from_a_progress_callback_ends_the_job():
    calls = []

    def stop(*args):
        calls.append(args)
        if len(calls) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        hbcont.branches(progress=stop)
    assert len(calls) == 3  # raised at once, not after the diagram
    # The extension is still usable afterwards.
    assert hbcont.branches(omega_min=600, omega_max=650).complete


def test_ctrl_c_interrupts_a_long_job():
    import signal
    import subprocess
    import sys
    import time

    script = (
        "import hbcont, sys\n"
        "print('start', flush=True)\n"
        "try:\n"
        "    hbcont.sweep(step=0.25)\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', flush=True)\n"
        "    sys.exit(3)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "start"
    time.sleep(1.0)
    sent = time.perf_counter()
    p.send_signal(signal.SIGINT)
    code = p.wait(timeout=30)
    waited = time.perf_counter() - sent
    assert code == 3 and p.stdout.read().strip() == "interrupted", code
    # The sweep takes a minute or more (2081 speeds each way); the interrupt ends it at the
    # next speed (about 30 ms; the bound is for a loaded machine).
    assert waited < 10.0, waited


def test_arrays_without_mass_or_beside_a_file_are_refused():
    import numpy as np

    # These used to build the default bearing, or the file as it is, without a word.
    with pytest.raises(ValueError, match="stiffness given without mass"):
        hbcont.Model(stiffness=np.eye(2), damping=np.eye(2))
    with pytest.raises(ValueError, match="omega given without mass"):
        hbcont.Model("data/models/duffing.json", omega=(0.1, 0.2))
    with pytest.raises(ValueError, match="mass: complex entries"):
        hbcont.Model(mass=np.array([1.0 + 1.0j]))
    scipy_sparse = pytest.importorskip("scipy.sparse")
    with pytest.raises(ValueError, match="stiffness: complex entries"):
        hbcont.Model(mass=[1.0], stiffness=scipy_sparse.csr_matrix(np.array([[1.0 + 2.0j]])))
