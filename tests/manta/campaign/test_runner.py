"""Campaigns: every run exactly once, the same as serial, failures retried and reported."""
from __future__ import annotations

import numpy as np
import pytest

from manta.campaign import monte_carlo, normal, replay, uniform

import quadrotor as q
import scale_campaign_model as model

DT = 0.01
DURATION = 0.5
RUNS = 24


def _campaign(client, **kw):
    kw.setdefault("metrics", model.METRICS)
    return monte_carlo(model.build, runs=RUNS, duration=DURATION, dt=DT, inputs=model.HOVER,
                       dispersions={"quad.body.mass": normal(1.5, 0.1),
                                    "quad.position": uniform([-1, -1, 4], [1, 1, 6])},
                       seed=100, chunk=5, client=client, **kw)


@pytest.fixture(scope="module")
def serial():
    return _campaign("serial")


def test_scale_campaign_table(serial):
    t = serial.table
    assert len(serial) == RUNS and serial.report.chunks == 5
    np.testing.assert_array_equal(serial["run"], np.arange(RUNS))
    np.testing.assert_array_equal(serial["seed"], 100 + np.arange(RUNS))
    assert set(np.asarray(serial["status"])) == {"ok"}
    names = list(t.columns) if hasattr(t, "columns") else list(t.dtype.names)
    assert names == ["run", "seed", "status", "quad.body.mass", "quad.position[1]",
                     "quad.position[2]", "quad.position[3]", "final_z", "gps_sd"]
    # dispersions took effect: heavier craft at hover throttle sink, lighter ones climb
    z0, m, z = serial["quad.position[3]"], serial["quad.body.mass"], serial["final_z"]
    assert np.corrcoef(m, z - z0)[0, 1] < -0.9
    assert 0.05 < np.mean(serial["gps_sd"]) < 0.6  # sigma 0.3 m, held at 10 Hz


def test_scale_campaign_replay_one_run(serial):
    k = 13
    traj = serial.replay(k)
    assert traj.seed == 113
    assert traj["quad.position"][-1, 2] == pytest.approx(serial["final_z"][k], abs=1e-12)
    row = {"seed": 113, "quad.body.mass": serial["quad.body.mass"][k],
           **{f"quad.position[{j}]": serial[f"quad.position[{j}]"][k] for j in (1, 2, 3)}}
    again = replay(model.build, row, duration=DURATION, dt=DT, parameters=["quad.body.mass"],
                   inputs=model.HOVER)
    np.testing.assert_array_equal(again["quad.position"], traj["quad.position"])


def test_scale_campaign_two_workers_equals_serial(serial, cluster):
    cluster.wait_for_workers(2, timeout=60)
    dist = _campaign(cluster)
    assert dist.report.workers == 2 and not dist.report.retried and not dist.report.failed
    np.testing.assert_array_equal(dist["run"], np.arange(RUNS))  # every run exactly once
    for name in ("seed", "quad.body.mass", "quad.position[3]", "final_z", "gps_sd"):
        np.testing.assert_array_equal(dist[name], serial[name], err_msg=name)


@pytest.mark.slow
def test_scale_campaign_survives_killed_worker(serial, cluster, tmp_path):
    metrics = {**model.METRICS, "sabotage": model.Sabotage(str(tmp_path), 110, "kill")}
    dist = _campaign(cluster, metrics=metrics)
    assert (tmp_path / "kill-110").exists()  # the worker really was killed
    np.testing.assert_array_equal(dist["final_z"], serial["final_z"])
    assert set(np.asarray(dist["status"])) == {"ok"}
    lost = dist.report.lost_workers
    assert lost and any(2 in chunks for _, chunks in lost), dist.report
    assert "lost worker" in str(dist.report)
    cluster.wait_for_workers(2, timeout=60)  # the nanny restarts it for the next tests


def test_scale_campaign_retry_once_then_report(serial, tmp_path):
    once = _campaign("serial", metrics={**model.METRICS,
                                        "s": model.Sabotage(str(tmp_path), 105, "raise_once")})
    assert [c for c, _, _ in once.report.retried] == [1] and not once.report.failed
    np.testing.assert_array_equal(once["final_z"], serial["final_z"])
    with pytest.warns(RuntimeWarning, match="failed twice"):
        bad = _campaign("serial", metrics={**model.METRICS,
                                           "s": model.Sabotage(str(tmp_path), 115, "raise")})
    status = np.asarray(bad["status"])
    assert list(status[15:20]) == ["failed"] * 5 and set(status[:15]) == {"ok"}
    assert np.all(np.isnan(bad["final_z"][15:20]))
    assert bad.report.failed[0][:2] == (3, [15, 16, 17, 18, 19])
    assert "sabotaged chunk at run 115" in str(bad.report)


def test_scale_campaign_retry_on_dask(cluster, tmp_path):
    once = _campaign(cluster, metrics={"s": model.Sabotage(str(tmp_path), 100, "raise_once")})
    assert [c for c, _, _ in once.report.retried] == [0] and not once.report.failed
    assert len(once) == RUNS


def test_scale_campaign_all_chunks_failing_raises(tmp_path):
    with pytest.raises(RuntimeError, match="every chunk failed.*sabotaged"):
        monte_carlo(model.build, runs=3, duration=0.05, dt=DT, client="serial", chunk=3,
                    metrics={"s": model.Sabotage(str(tmp_path), 0, "raise")})


def test_scale_campaign_rejects_bad_dispersion():
    with pytest.raises(ValueError, match="quad.body.mass.*1 value"):
        monte_carlo(model.build, runs=4, duration=0.1, dt=DT, client="serial",
                    dispersions={"quad.body.mass": normal([1.5, 1.5], [0.1, 0.1])})
    with pytest.raises(ValueError, match="cannot promote"):
        monte_carlo(model.build, runs=4, duration=0.1, dt=DT, client="serial",
                    dispersions={"quad.body.nope": normal(1.0, 0.1)})


def test_scale_campaign_closed_loop_and_replay():
    res = monte_carlo(model.build, runs=6, duration=3.0, dt=DT, inputs=model.altitude_hold,
                      dispersions={"quad.body.mass": normal(1.5, 0.05)}, seed=7, chunk=4,
                      client="serial", metrics={"final_z": model.final_altitude})
    # proportional-derivative hold: the steady offset is the unmodelled weight m g / (6 m0)
    expected = model.ALTITUDE + 1.0 - quad_err(res["quad.body.mass"])
    np.testing.assert_allclose(res["final_z"], expected, atol=0.05)
    traj = res.replay(5)
    assert traj["quad.position"][-1, 2] == pytest.approx(res["final_z"][5], abs=1e-12)


def quad_err(mass):
    import quadrotor
    return (mass - quadrotor.MASS) * quadrotor.G / (6.0 * quadrotor.MASS)


def test_scale_campaign_builds_are_told_apart():
    """Two builds with the same code but different constants share no cached simulator."""
    import functools

    import quadrotor
    quiet = functools.partial(quadrotor.build, noise=False)  # (sinking slowly: 0.2 s only)
    noisy = functools.partial(quadrotor.build, noise=True)
    a = monte_carlo(quiet, runs=2, duration=0.2, dt=DT, client="serial", inputs=model.HOVER,
                    metrics={"gps_sd": model.gps_spread})
    b = monte_carlo(noisy, runs=2, duration=0.2, dt=DT, client="serial", inputs=model.HOVER,
                    metrics={"gps_sd": model.gps_spread})
    assert np.all(a["gps_sd"] < 1e-9) and np.all(b["gps_sd"] > 0.01)


def test_scale_campaign_progress_bar(capsys):
    monte_carlo(model.build, runs=4, duration=0.05, dt=DT, client="serial", chunk=2,
                progress=True)
    err = capsys.readouterr().err
    assert "campaign" in err and "4/4" in err


def test_replay_uses_the_campaigns_integrator_noise_and_only_dispersed_columns():
    from manta.campaign import monte_carlo, normal

    def build():
        w = q.build()
        w.craft("quad").position = (0.0, 0.0, 5.0)
        return w

    metrics = {"quad.position": lambda tr: tr["quad.position"][:, -1, 2],
               "gps_sd": lambda tr: tr["quad.gps.position"][:, :, 0].std(axis=1)}
    res = monte_carlo(build, runs=3, duration=0.2, dt=0.004, client="serial", seed=4,
                      integrator="euler", noise=False, inputs=q.throttles(0.7),
                      dispersions={"quad.body.mass": normal(1.5, 0.05)}, metrics=metrics)
    for k in range(3):
        tr = res.replay(k)
        assert tr["quad.position"][0, 2] == 5.0                 # not the metric column
        assert tr["quad.position"][-1, 2] == pytest.approx(res["quad.position"][k], abs=1e-12)
        assert tr["quad.gps.position"][:, 0].std() == pytest.approx(res["gps_sd"][k], abs=1e-12)


def test_a_constant_dispersion_is_explained():
    from manta.campaign import monte_carlo
    with pytest.raises(ValueError, match="must give 2 finite values"):
        monte_carlo(q.build, runs=2, duration=0.01, dt=0.004, client="serial",
                    dispersions={"quad.body.mass": 1.5})
