"""`manta campaign MODEL.py`: the table, the histograms, the report; serial and on a scheduler."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from manta.cli import main

MODEL = str(Path(__file__).resolve().parents[2] / "support" / "scale_cli_model.py")


def _read(path: Path) -> dict:
    lines = path.read_text().splitlines()
    head = lines[0].split(",")
    rows = [ln.split(",") for ln in lines[1:]]
    return {h: [r[i] for r in rows] for i, h in enumerate(head)}


def test_scale_cli_campaign_serial(tmp_path, capsys):
    out = tmp_path / "c"
    rc = main(["campaign", MODEL, "--runs", "12", "--duration", "0.5", "--dt", "0.01",
               "--serial", "--chunk", "5", "--out", str(out)])
    assert rc == 0
    table = _read(out / "results.csv")
    assert list(table) == ["run", "seed", "status", "quad.body.mass", "climb"]
    assert table["run"] == [str(k) for k in range(12)] and set(table["status"]) == {"ok"}
    mass, climb = (np.array(table[k], float) for k in ("quad.body.mass", "climb"))
    assert np.corrcoef(mass, climb)[0, 1] < -0.9  # heavier sinks at the same throttle
    assert (out / "summary.png").stat().st_size > 5000
    assert "12 runs in 3 chunks" in (out / "report.txt").read_text()
    assert "results.csv" in capsys.readouterr().out


def test_scale_cli_campaign_on_scheduler(tmp_path, cluster):
    cluster.wait_for_workers(2, timeout=60)
    out = tmp_path / "d"
    rc = main(["campaign", MODEL, "--runs", "12", "--duration", "0.5", "--dt", "0.01",
               "--scheduler", cluster.scheduler.address, "--chunk", "5", "--out", str(out)])
    assert rc == 0
    serial = tmp_path / "s"
    main(["campaign", MODEL, "--runs", "12", "--duration", "0.5", "--dt", "0.01", "--serial",
          "--chunk", "5", "--out", str(serial)])
    assert (out / "results.csv").read_text() == (serial / "results.csv").read_text()
    assert "2 worker(s)" in (out / "report.txt").read_text()


def test_scale_cli_campaign_help(capsys):
    with pytest.raises(SystemExit):
        main(["campaign", "--help"])
    assert "--scheduler" in capsys.readouterr().out
