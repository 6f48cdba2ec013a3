"""Telemetry streamed to Parquet while the run goes (issue 13, flat memory): the file holds exactly
the telemetry an in-memory run returns, in row groups; a failing sink stops the run with its error."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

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


def test_outputs_read_from_row_groups_equal_those_from_memory(tmp_path):
    """Chunk boundaries (37 rows) fall inside decimation strides, chart buckets, spans and samplings."""
    from heliotrope import interchange
    from heliotrope.replay import data

    scenario = mission.default_scenario()
    path = tmp_path / "t.parquet"
    stream = telemetry_file.ParquetStream(path)
    native.run_case(scenario, hours=HOURS, telemetry_sink=stream, chunk_rows=37)
    stream.close()
    assert pq.ParquetFile(path).num_row_groups == 5
    df = telemetry_file.read(path)
    epoch0 = interchange.epoch_utc(scenario)
    for max_samples, max_buckets in ((500, 300), (23, 17), (181, 181), (7, 400), (1, 1)):
        assert data.pack_case(path, "c", epoch0, max_samples=max_samples, max_buckets=max_buckets) == \
            data.pack_case(df, "c", epoch0, max_samples=max_samples, max_buckets=max_buckets)
    dated = lambda p: [ln for ln in p.read_text().splitlines() if not ln.startswith("CREATION_DATE")]  # noqa: E731
    for name, write, kwargs in (("o.oem", interchange.write_oem, {"orbit_step_s": 7.0}),
                                ("a.aem", interchange.write_aem, {"attitude_step_s": 3.0}),
                                ("c.czml", interchange.write_czml, {"orbit_step_s": 11.0, "attitude_step_s": 2.0})):
        a, b = write(tmp_path / f"file_{name}", path, scenario, "c", **kwargs), write(tmp_path / name, df, scenario, "c", **kwargs)
        assert dated(a) == dated(b), name


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 60), cuts=st.lists(st.integers(1, 59), max_size=6), seed=st.integers(0, 2**32 - 1),
       step=st.sampled_from([0.5, 1.0, 2.5, 7.0]))
def test_sampling_and_sign_continuity_do_not_depend_on_the_chunks(n, cuts, seed, step):
    from heliotrope import interchange

    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.2, 2.0, n))
    q = np.cumsum(rng.normal(0.0, 0.3, (n, 4)), axis=0) + [0.0, 0.0, 0.0, 1.0]
    q *= rng.choice([-1.0, 1.0], (n, 1))                        # arbitrary signs, as a recorder may give
    bounds = [0, *sorted({c for c in cuts if c < n}), n]
    every, continuous = interchange._Every(step, n), interchange._Continuous()
    kept = np.concatenate([a + every(t[a:b]) for a, b in zip(bounds, bounds[1:])])
    assert np.array_equal(kept, np.concatenate([interchange._Every(step, n)(t)]))
    assert kept[0] == 0 and kept[-1] == n - 1
    joined = np.concatenate([continuous(q[a:b]) for a, b in zip(bounds, bounds[1:])])
    np.testing.assert_array_equal(joined, interchange._Continuous()(q))
    assert np.all(np.sum(joined[1:] * joined[:-1], axis=1) >= 0.0)


def test_a_run_without_figures_imports_no_dataframe_or_plotting_library(tmp_path):
    import subprocess
    import sys

    code = ("import sys; from heliotrope.cli import app; "
            f"app(['run', sys.argv[1], '--out', sys.argv[2], '--hours', '{HOURS}', '--no-figures'], standalone_mode=False); "
            "print(sorted(m for m in ('pandas', 'matplotlib') if m in sys.modules))")
    scenario = tmp_path / "s.toml"
    scenario.write_text(native.sample_mission_toml())
    out = subprocess.run([sys.executable, "-c", code, str(scenario), str(tmp_path / "out")], capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]"
    assert {"replay.html", "sun_track.czml", "telemetry_sun_track.parquet"} <= {p.name for p in (tmp_path / "out").iterdir()}


def test_arrow_tables_are_what_pandas_writes():
    import pyarrow as pa

    columns = {"t_s": np.arange(4.0), "payload_op": np.array([0.0, 1.0, 1.0, 0.0]), "target_id": np.array([3.0, 1, 2, 0]),
               "dod": np.array([0.1, np.nan, 0.2, 0.3])}
    ours = telemetry_file.arrow_table(telemetry_file.typed(columns))
    theirs = pa.Table.from_pandas(telemetry_file.frame(columns), preserve_index=False)
    assert ours.equals(theirs) and ours.schema.equals(theirs.schema, check_metadata=True)
    with pytest.raises(TypeError, match="column 'name'"):
        telemetry_file.arrow_table({"name": np.array(["a", "b"])})


def test_a_results_tables_are_dataframes_built_on_first_read():
    import dataclasses

    r = mission.run(hours=HOURS)
    assert isinstance(r.columns("telemetry"), dict) and isinstance(r.columns("passes"), dict)
    assert isinstance(r.telemetry, pd.DataFrame) and r.telemetry is r.telemetry       # built once, then kept
    assert r.columns("telemetry") is r.telemetry
    assert r.telemetry["payload_op"].dtype == bool and r.telemetry["target_id"].dtype == np.int64
    assert list(r.targets.columns) == ["target_id", "lat_deg", "lon_deg", "alt_km"]
    blind = dataclasses.replace(r, passes=r.passes.iloc[:0])
    assert len(blind.passes) == 0 and len(r.passes) > 0 and blind.telemetry is r.telemetry
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.telemetry = None


def test_a_run_streamed_elsewhere_writes_its_whole_file_into_the_output_directory(tmp_path):
    r = mission.run(hours=HOURS, telemetry_path=tmp_path / "elsewhere.parquet", keep_channels=lambda c: c == "t_s")
    mission.write_case(r, tmp_path / "out")
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "out" / "telemetry_sun_track.parquet"),
                                  pd.read_parquet(tmp_path / "elsewhere.parquet"))


def test_the_writer_thread_writes_the_file_written_in_line(tmp_path):
    # Chunks written on the stream's thread: the same bytes as the same row groups written in the
    # caller's thread, one after the other.
    chunks = []
    native.run_case(mission.default_scenario(), hours=HOURS, telemetry_sink=chunks.append, chunk_rows=50)
    stream = telemetry_file.ParquetStream(tmp_path / "thread.parquet")
    for c in chunks:
        stream(c)
    stream.flush()
    assert stream.rows == 181
    stream.close()
    tables = [telemetry_file.arrow_table(telemetry_file.typed(c)) for c in chunks]
    with pq.ParquetWriter(tmp_path / "inline.parquet", tables[0].schema) as writer:
        for t in tables:
            writer.write_table(t)
    assert (tmp_path / "thread.parquet").read_bytes() == (tmp_path / "inline.parquet").read_bytes()


def test_a_writer_error_is_raised_by_the_next_call_and_the_file_still_closes(tmp_path):
    stream = telemetry_file.ParquetStream(tmp_path / "bad.parquet")
    good = {"t_s": np.arange(3.0), "payload_op": np.array([0.0, 1.0, 0.0])}
    stream(good)
    stream({"t_s": np.array(["a", "b"])})  # handed over: the writer thread fails on it
    with pytest.raises(TypeError, match="t_s"):
        stream(good)  # raises before taking its chunk (the run then stops)
    stream.close()
    stream.close()  # once closed, nothing more (no empty table over the file)
    assert len(pd.read_parquet(tmp_path / "bad.parquet")) == 3
    stream = telemetry_file.ParquetStream(tmp_path / "bad2.parquet")
    stream({"t_s": np.array(["a"])})
    with pytest.raises(TypeError, match="t_s"):
        stream.close()
