"""Parameter studies: local processes and a Dask cluster give the serial results, in input
order, with a failed model's error in its slot."""

import json

import pytest

import hbcont


def bearings():
    base = json.load(open("data/bearing.json"))
    models = [hbcont.Model({**base, "clearance": c * 1e-6}) for c in (16.0, 20.0, 24.0)]
    # A clearance the model refuses: its job fails, the others go on.
    bad = dict(base)
    models.insert(1, bad)
    bad["clearance"] = -1.0
    return models


OPTIONS = dict(max_period=1)


def first_pd(d):
    return min(s.omega for s in d.special_points if s.kind == "pd")


def check(results, serial):
    assert len(results) == len(serial) == 4
    assert isinstance(results[1], ValueError) and "/clearance" in str(results[1])
    for r, s in zip(results, serial):
        if isinstance(s, Exception):
            assert type(r) is type(s) and str(r) == str(s)
        else:
            assert r.files() == s.files()


@pytest.fixture(scope="module")
def serial():
    return hbcont.study(bearings(), "branches", processes=1, **OPTIONS)


def test_serial_is_the_jobs_one_by_one(serial):
    models = bearings()
    assert serial[0].files() == hbcont.branches(models[0], **OPTIONS).files()
    assert isinstance(serial[1], ValueError)
    # The first PD speed moves with the clearance (a stiffer contact at smaller clearance).
    pds = [first_pd(serial[i]) for i in (0, 2, 3)]
    assert pds == sorted(pds, reverse=True) or pds == sorted(pds)
    assert len(set(pds)) == 3


def test_local_processes(serial):
    check(hbcont.study(bearings(), "branches", processes=2, **OPTIONS), serial)


def test_dask_local_cluster(serial):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        check(hbcont.study(bearings(), "branches", client=client, **OPTIONS), serial)


def test_unknown_job():
    with pytest.raises(ValueError, match="unknown job"):
        hbcont.study([hbcont.Model()], "atlas")
