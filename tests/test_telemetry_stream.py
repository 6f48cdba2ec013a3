"""Telemetry streamed to Parquet while the run goes (issue 13, flat memory): the file holds exactly
the telemetry an in-memory run returns, in row groups; a failing sink stops the run with its error."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

import heliotrope
from heliotrope import mission, telemetry_file
from heliotrope._native import mission as native

HOURS = 0.05  # 181 samples at 1 Hz


def test_a_streamed_run_writes_the_telemetry_a_plain_run_returns(tmp_path):
    path = tmp_path / "telemetry.parquet"
    plain = mission.run(hours=HOURS)
    streamed = mission.run(hours=HOURS, telemetry_path=path)
    assert streamed.telemetry_path == path and len(streamed.telemetry) == 0
    assert list(streamed.telemetry.columns) == list(plain.telemetry.columns)
    pd.testing.assert_frame_equal(pd.read_parquet(path), plain.telemetry)
    pd.testing.assert_frame_equal(telemetry_file.read(path), plain.telemetry)
    strip = lambda s: {k: v for k, v in s.items() if k != "wall_time_s"}  # noqa: E731
    assert strip(streamed.summary) == strip(plain.summary)
    assert telemetry_file.read(path, ["t_s", "q_bi_eta", "no_such_channel"]).columns.tolist() == ["t_s", "q_bi_eta"]


def test_chunks_are_row_groups_and_the_last_is_the_remainder(tmp_path):
    chunks = []
    out = native.run_case(mission.default_scenario(), hours=HOURS, telemetry_sink=chunks.append, chunk_rows=50)
    assert [len(c["t_s"]) for c in chunks] == [50, 50, 50, 31]
    assert all(len(v) == 0 for v in out["telemetry"].values())
    t = np.concatenate([c["t_s"] for c in chunks])
    assert np.allclose(t, np.arange(181.0), rtol=0, atol=1e-9)
    stream = telemetry_file.ParquetStream(tmp_path / "t.parquet")
    for c in chunks:
        stream(c)
    stream.close()
    assert pq.ParquetFile(tmp_path / "t.parquet").num_row_groups == 4


def test_a_failing_sink_stops_the_run_with_its_error():
    def sink(chunk):
        raise ValueError("disk full")

    with pytest.raises(ValueError, match="disk full"):
        native.run_case(mission.default_scenario(), hours=HOURS, telemetry_sink=sink, chunk_rows=50)
    with pytest.raises(heliotrope.ConfigError, match="chunk_rows"):
        native.run_case(mission.default_scenario(), hours=HOURS, telemetry_sink=sink, chunk_rows=0)


def test_an_empty_stream_still_leaves_a_readable_table(tmp_path):
    stream = telemetry_file.ParquetStream(tmp_path / "e.parquet")
    stream.close(["t_s", "payload_op", "slewing", "est_3sigma_ok", "target_visible_est", "target_id"])
    df = pd.read_parquet(tmp_path / "e.parquet")
    assert len(df) == 0 and df["payload_op"].dtype == bool and df["target_id"].dtype == np.int64


def test_streamed_outputs_match_the_in_memory_ones(tmp_path):
    from heliotrope import run_outputs

    scenario = mission.default_scenario()
    (tmp_path / "s").mkdir()
    plain = mission.run(scenario, hours=HOURS)
    streamed = mission.run(scenario, hours=HOURS, telemetry_path=tmp_path / "s" / "telemetry_sun_track.parquet",
                           keep_channels=lambda c: c.startswith("q_bi"))
    assert list(streamed.telemetry.columns) == ["q_bi_e1", "q_bi_e2", "q_bi_e3", "q_bi_eta"]
    assert len(streamed.telemetry) == len(plain.telemetry)
    run_outputs.write(tmp_path / "p", {"sun_track": plain}, scenario, figures=False)
    run_outputs.write(tmp_path / "s", {"sun_track": streamed}, scenario, figures=False)
    dated = lambda p: [ln for ln in p.read_text().splitlines() if not ln.startswith("CREATION_DATE")]  # noqa: E731
    for name in ("replay.html", "orbit_sun_track.oem", "attitude_sun_track.aem", "sun_track.czml"):
        assert dated(tmp_path / "s" / name) == dated(tmp_path / "p" / name), name
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "s" / "telemetry_sun_track.parquet"), plain.telemetry)
