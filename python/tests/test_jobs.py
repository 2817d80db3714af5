"""The jobs from Python give the command line's files, byte for byte, and numpy arrays of the
right dtypes and shapes."""

import json
import re
import pathlib
import threading

import numpy as np
import pytest
import scipy.io
import scipy.sparse

import hbcont


def cli_files(cli, tmp_path, *args):
    out = tmp_path / "cli"
    cli("branches", "--no-plots", "--out", str(out), *args)
    return {p.name: p.read_text() for p in out.glob("*.json")}


def test_default_diagram_equals_the_cli(cli, tmp_path):
    files = cli_files(cli, tmp_path)
    d = hbcont.branches()
    assert d.files() == files
    assert d.to_json() == files["diagram.json"]
    assert d.complete
    assert list(d.branches) == ["p1", "p2-a"]
    # The flagship's special points as the README's table gives them (to 7 decimals), within
    # the location tolerance the diagram states for each (1e-6 rad/s: the location stops
    # there, so a change of the path, such as the corrector's, moves them within it).
    for sid, omega in [("pd-1", 697.5034302), ("ns-4", 926.5033275)]:
        p = d.special(sid)
        assert p.json["omega_tolerance"] <= 1e-6
        assert p.omega == pytest.approx(omega, abs=p.json["omega_tolerance"])
    assert d.special("pd-1").child == "p2-a"
    assert 5e-5 < d.special("pd-1").parameter_error < 2e-4
    assert abs(d.special("pd-1").multiplier + 1) < 1e-6


def test_arrays_have_dtypes_and_shapes():
    d = hbcont.branches(omega_min=600, omega_max=750)
    p1 = d.branches["p1"]
    n = len(p1)
    assert n > 3
    for a, dtype in [
        (p1.omega, np.float64),
        (p1.parameter, np.float64),
        (p1.peak["x"], np.float64),
        (p1.amplitude["y"], np.float64),
        (p1.leading_modulus, np.float64),
        (p1.multipliers, np.complex128),
        (p1.stable, np.bool_),
    ]:
        assert a.dtype == dtype
        assert a.shape[0] == n
    assert p1.multipliers.shape == (n, 4)
    # Stability is the leading multiplier inside the unit circle, point by point.
    np.testing.assert_array_equal(p1.stable, np.abs(p1.multipliers).max(axis=1) < 1)
    np.testing.assert_allclose(p1.leading_modulus, np.abs(p1.multipliers[:, 0]), rtol=1e-12)
    o = p1.points[0]
    assert o.cos["x"].shape == (16,) and o.sin["y"].dtype == np.float64
    assert o.omega == p1.omega[0]


def test_solve_equals_solve_json(cli):
    for period in (1, 2):
        ref = cli("solve", "--omega", "750", "--period", str(period), "--json").stdout
        o = hbcont.solve(omega=750.0, period=period)
        assert o.to_json() == ref
        assert o.period == period
        assert o.multipliers.dtype == np.complex128 and o.multipliers.shape == (4,)
    # At 750 rad/s period 1 is unstable (beyond pd-1) and period 2 stable.
    assert not hbcont.solve(omega=750.0).stable
    assert hbcont.solve(omega=750.0, period=2).stable


def test_simulate_and_sweep_equal_the_cli(cli, tmp_path):
    args = ["--omega", "600", "--max-periods", "200"]
    ref = cli("simulate", *args, "--json").stdout
    s = hbcont.simulate(omega=600.0, max_periods=200)
    assert s.to_json() == ref
    assert s.motion == "period-1"
    assert s.poincare.shape == (s.json["sampled_periods"], 4)
    # The exact exponent of a settled periodic motion (monodromy) is -c/(2m) for the bearing.
    assert s.lyapunov_monodromy == pytest.approx(-200.0 / (2 * 0.6), rel=1e-6)
    out = tmp_path / "sweep"
    cli("sweep", "--omega-min", "600", "--omega-max", "620", "--step", "5", "--no-hb", "--out", str(out))
    calls = []
    w = hbcont.sweep(omega_min=600, omega_max=620, step=5, progress=lambda k, n: calls.append((k, n)))
    assert w.to_json() == (out / "sweep.json").read_text()
    np.testing.assert_array_equal(w.up.omega, [600, 605, 610, 615, 620])
    np.testing.assert_array_equal(w.down.omega, w.up.omega[::-1])
    assert sorted(calls) == [(k, 10) for k in range(1, 11)]


def test_model_from_a_file_a_dict_and_arrays(cli, tmp_path, root):
    path = "data/models/linear-chain.json"
    files = cli_files(cli, tmp_path, "--model", path)
    from_file = hbcont.branches(hbcont.Model(path))
    assert from_file.files() == files
    definition = json.loads((root / path).read_text())
    # The dict (Matrix Market read relative to base_dir) and the arrays give the same branch
    # files; only diagram.json's model label differs.
    from_dict = hbcont.branches(hbcont.Model(definition, base_dir=root / "data/models"))
    k = scipy.io.mmread(str(root / "data/models/linear-chain-K.mtx"))
    c = np.zeros((3, 3))
    for i, j, v in definition["damping"]["triplets"]:
        c[i, j] += v
    from_arrays = hbcont.branches(
        hbcont.Model(
            mass=np.array([1.0, 2.0, 1.5]),
            damping=c,
            stiffness=scipy.sparse.csr_matrix(k),
            dofs=["q1", "q2", "q3"],
            excitation=definition["excitation"],
            omega=(0.2, 2.5),
        )
    )
    def without_run_id(text):
        # The run id hashes every file of the run, diagram.json's model label included.
        return re.sub(r'"run_id": "[0-9a-f]{16}"', '"run_id": ""', text)

    for d in (from_dict, from_arrays):
        got = d.files()
        assert set(got) == set(files)
        assert len({json.loads(t)["run_id"] for t in got.values()}) == 1
        for name in files:
            if name != "diagram.json":
                assert without_run_id(got[name]) == without_run_id(files[name]), name
        a, b = json.loads(got["diagram.json"]), json.loads(files["diagram.json"])
        assert a["special_points"] == b["special_points"] and a["zones"] == b["zones"]


def test_progress_and_the_gil():
    seen = []
    done = threading.Event()
    result = {}

    def work():
        result["d"] = hbcont.branches(progress=lambda b, w: seen.append((b, w)))
        done.set()

    t = threading.Thread(target=work)
    t.start()
    # Python code runs here while the job runs: the GIL is released during the computation.
    ticks = 0
    while not done.is_set():
        ticks += 1
    t.join()
    assert ticks > 10_000, ticks
    assert {b for b, _ in seen} == {"p1", "p2-a"}
    assert all(isinstance(w, float) and 480 <= w <= 1000 for _, w in seen)
    assert result["d"].complete


def test_pickles(tmp_path):
    import pickle

    m = hbcont.Model("data/models/duffing.json")
    m2 = pickle.loads(pickle.dumps(m))
    assert m2.definition == m.definition
    d = hbcont.branches(m2)
    d2 = pickle.loads(pickle.dumps(d))
    assert d2.to_json() == d.to_json()
    np.testing.assert_array_equal(d2.branches["p1"].omega, d.branches["p1"].omega)
    assert pathlib.Path("data/models/duffing.json").exists()


def test_chart_equals_the_cli(cli, tmp_path):
    args = dict(param="/load", param_min=2, param_max=20, max_period=1, at=[4, 9])
    out = tmp_path / "chart"
    cli("chart", "--param", "/load", "--param-min", "2", "--param-max", "20", "--max-period", "1",
        "--at", "4.0,9.0", "--no-plots", "--out", str(out))
    c = hbcont.chart(**args)
    assert c.to_json() == (out / "chart.json").read_text()
    # The two PD curves through the diagram's points at 6 N; the curves of instabilities absent
    # there (period 1's NS and a fold) start at region levels, with no point of that diagram.
    assert {i for i, k in c.curves.items() if k.through} == {"pd-c1", "pd-c2"}
    seeded = sorted((k.kind, k.start[0]) for k in c.curves.values() if not k.through)
    assert [kind for kind, _ in seeded] == ["fold", "ns"] and all(p != 6.0 for _, p in seeded)
    k = c.curves["pd-c1"]
    assert k.omega.dtype == np.float64 and k.multiplier.dtype == np.complex128
    assert k.omega.shape == k.parameter.shape == k.multiplier.shape
    np.testing.assert_allclose(k.multiplier.real, -1.0, atol=1e-6)
    # The curve through pd-1 rises with the load: its Omega at 4 N lies below pd-1's at the
    # model's 6 N, and at 9 N above it.
    d = hbcont.branches(max_period=1)
    # `at` holds the requested values and the region levels (12 by default), along the curve.
    i4 = int(np.argmin(abs(k.at_parameter - 4.0)))
    i9 = int(np.argmin(abs(k.at_parameter - 9.0)))
    assert abs(k.at_parameter[i4] - 4.0) < 1e-6 and abs(k.at_parameter[i9] - 9.0) < 1e-6
    assert "pd-1" in k.through and k.start == (6.0, d.special("pd-1").omega)
    assert k.at_omega[i4] < d.special("pd-1").omega < k.at_omega[i9]


def test_a_large_model_from_sparse_arrays_equals_the_cli(cli, tmp_path):
    """A chain of 8 masses (16 dofs, above the dense path's 10) given as scipy.sparse arrays
    takes the large-model path like its model file does: the same `solve --json` point,
    with the leading multipliers by Arnoldi."""
    out = tmp_path / "chain"
    cli("model", "chain", "--n", "8", "--out", str(out))
    path = out / "chain-8.json"
    ref = cli("solve", "--model", str(path), "--omega", "600", "--json").stdout
    d = json.loads(path.read_text())
    k = scipy.sparse.csr_matrix(scipy.io.mmread(str(out / "chain-8-K.mtx")))
    c = scipy.sparse.csr_matrix(scipy.io.mmread(str(out / "chain-8-C.mtx")))
    m = hbcont.Model(
        mass=np.array(d["mass"]["diagonal"]),
        damping=c,
        stiffness=k,
        dofs=d["dofs"],
        elements=d["elements"],
        excitation=d["excitation"],
        omega=(480.0, 1000.0),
    )
    o = hbcont.solve(m, omega=600.0)
    assert json.loads(o.to_json())["floquet"]["method"] == "arnoldi-sdirk3"
    assert o.to_json() == ref
    assert o.multipliers.shape[0] >= 4 and o.stable


def test_a_given_discretisation_equals_the_cli(cli, tmp_path):
    files = cli_files(cli, tmp_path, "--omega-min", "600", "--omega-max", "650", "--harmonics", "8", "--samples", "256")
    d = hbcont.branches(omega_min=600, omega_max=650, harmonics=8, samples=256)
    assert d.files() == files
    assert d.settings["discretisation"] == "given" and d.settings["harmonics_p1"] == 8



def test_results_say_what_they_are():
    d = hbcont.branches(omega_min=600, omega_max=650, max_period=1)
    assert repr(d).startswith("<Diagram: 1 branches (p1), ")
    b = d.branches["p1"]
    assert repr(b).startswith(f"<Branch 'p1', period 1, {len(b)} points (")
    assert "600 -> 650" in repr(b)
    o = hbcont.solve(omega=500.0)
    assert repr(o).startswith("<Orbit period 1 at Omega = 500: peak x=")
    assert ("stable" in repr(o)) and "|mu_1| = " in repr(o)
    full = hbcont.branches()
    assert repr(full.branches["p2-a"].points[0]).startswith("<Orbit period 2 at Omega = ")
    s = hbcont.simulate(omega=500.0, periods=10, max_periods=10)
    assert repr(s).startswith("<Simulation at Omega = 500: ")
