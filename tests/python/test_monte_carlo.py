"""Monte Carlo campaigns (quadrobust.monte_carlo): specs, sampling, determinism on every
executor, resume, summaries and their intervals, figures and the CLI."""

import json
import math
import multiprocessing
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

import quadrobust as qr
# by name: the package may export the function monte_carlo under the module's name
from quadrobust.monte_carlo import (LogNormal, Normal, Scale, TruncatedNormal, Uniform,
                                    bootstrap_mean_ci, draw_samples, monte_carlo, parse_spec,
                                    plot_metric_distribution, plot_metric_vs_parameters,
                                    read_table, summarize, wilson_interval)

pd = pytest.importorskip("pandas")

UNCERTAINTY = {
    "parameter_error.mass_scale": Uniform(0.7, 1.3),
    "parameter_error.inertia_scale": TruncatedNormal(1.0, 0.2, 0.7, 1.3),
    "wind.mean_velocity": Scale(LogNormal(0.0, 0.3)),
}
VARIANTS = ["classical", "oracle"]
N = 16


def short_hover(duration=1.5):
    s = qr.Scenario.hover()
    s.duration = duration
    return s


def deterministic(table):
    """Every column but wall_seconds (the only one that changes from run to run)."""
    return table.drop(columns=["wall_seconds"]).reset_index(drop=True)


@pytest.fixture(scope="module")
def reference():
    """The campaign on the default thread pool: the table every other executor must give."""
    return monte_carlo(short_hover(), UNCERTAINTY, n=N, seed=11, variants=VARIANTS, progress=False)


# ----------------------------------------------------------------------------- specs

@pytest.mark.parametrize("spec, rule", [
    (Uniform(1.3, 0.7), "low (1.3) must be < high"),
    (Uniform(0.0, math.inf), "must be a finite number"),
    (Normal(1.0, 0.0), "std (0.0) must be > 0"),
    (LogNormal(0.0, -1.0), "sigma (-1.0) must be > 0"),
    (TruncatedNormal(1.0, 0.1, 1.2, 1.1), "low (1.2) must be < high"),
    (TruncatedNormal(0.0, 1.0, 40.0, 41.0), "it must hold at least 1e-9"),
    (Scale(0.5), "Scale takes a distribution"),
    ({"kind": "gamma", "a": 1}, "kind ('gamma') must be one of"),
    ({"kind": "uniform", "low": 0.7}, "takes low, high; got low"),
    ("uniform(0.7)", "uniform takes 2 numbers"),
    ("weibull(1,2)", "unknown distribution 'weibull'"),
    ("uniform(a,2)", "low ('a') is not a number"),
    (3.0, "is not a distribution"),
])
def test_bad_specs_name_the_path_and_rule(spec, rule):
    with pytest.raises(ValueError) as err:
        parse_spec("parameter_error.mass_scale", spec)
    assert "'parameter_error.mass_scale'" in str(err.value)
    assert rule in str(err.value)


def test_spec_forms_agree():
    assert parse_spec("p", "uniform(0.7, 1.3)") == Uniform(0.7, 1.3)
    assert parse_spec("p", {"kind": "uniform_scale", "low": 0.7, "high": 1.3}) == \
        Scale(Uniform(0.7, 1.3))
    assert parse_spec("p", "scale(normal(1,0.1))") == Scale(Normal(1.0, 0.1))
    assert parse_spec("p", "truncnormal(1,0.1,0.8,1.2)") == TruncatedNormal(1, 0.1, 0.8, 1.2)
    assert parse_spec("p", Scale(LogNormal(0, 0.1)).to_dict()) == Scale(LogNormal(0, 0.1))


def test_bad_paths_and_arguments_fail_before_any_run():
    base = short_hover()
    with pytest.raises(ValueError, match="has no field 'mas'"):
        monte_carlo(base, {"parameter_error.mas": Uniform(0, 1)}, n=2)
    with pytest.raises(ValueError, match="'seed': every sample gets its own run seed"):
        monte_carlo(base, {"seed": Uniform(0, 1)}, n=2)
    with pytest.raises(ValueError, match="is a vector of 3; give a Scale"):
        monte_carlo(base, {"wind.mean_velocity": Uniform(0, 1)}, n=2)
    with pytest.raises(ValueError, match="the field is an integer"):
        monte_carlo(base, {"substeps": Uniform(1, 2)}, n=2)
    with pytest.raises(ValueError, match=r"n \(0\) must be an integer >= 1"):
        monte_carlo(base, {}, n=0)
    with pytest.raises(ValueError, match="monte_carlo seed"):
        monte_carlo(base, {}, n=1, seed=-1)
    with pytest.raises(ValueError, match="sampler"):
        monte_carlo(base, {}, n=1, sampler="halton")
    with pytest.raises(ValueError, match="'nonsense' must be one of"):
        monte_carlo(base, {}, n=1, variants=["nonsense"])


# ----------------------------------------------------------------------------- sampling

def test_samples_are_seeded_and_prefix_stable():
    seeds_a, values_a = draw_samples(UNCERTAINTY, 40, seed=5)
    seeds_b, values_b = draw_samples(UNCERTAINTY, 40, seed=5)
    seeds_k, values_k = draw_samples(UNCERTAINTY, 12, seed=5)
    seeds_c, values_c = draw_samples(UNCERTAINTY, 40, seed=6)
    assert seeds_a.dtype == np.uint64 and len(set(seeds_a.tolist())) == 40
    np.testing.assert_array_equal(seeds_a, seeds_b)
    np.testing.assert_array_equal(seeds_a[:12], seeds_k)  # sample i does not depend on n
    assert not np.array_equal(seeds_a, seeds_c)
    for p in UNCERTAINTY:
        np.testing.assert_array_equal(values_a[p], values_b[p])
        np.testing.assert_array_equal(values_a[p][:12], values_k[p])
        assert not np.array_equal(values_a[p], values_c[p])


def test_distributions_have_their_laws():
    specs = {"u": Uniform(2.0, 5.0), "n": Normal(3.0, 0.5), "l": LogNormal(0.1, 0.2),
             "t": TruncatedNormal(1.0, 0.5, 0.8, 2.0)}
    _, v = draw_samples(specs, 20000, seed=1)
    assert v["u"].min() >= 2.0 and v["u"].max() < 5.0
    assert abs(v["u"].mean() - 3.5) < 4 * 3 / math.sqrt(12 * 20000)
    assert abs(v["n"].mean() - 3.0) < 4 * 0.5 / math.sqrt(20000)
    assert abs(v["n"].std() - 0.5) < 0.02
    assert abs(np.log(v["l"]).mean() - 0.1) < 4 * 0.2 / math.sqrt(20000)
    assert v["t"].min() >= 0.8 and v["t"].max() <= 2.0
    # the truncated normal's mean: mu + sd (phi(a) - phi(b)) / (Phi(b) - Phi(a))
    from statistics import NormalDist
    z = NormalDist()
    a, b = (0.8 - 1.0) / 0.5, (2.0 - 1.0) / 0.5
    mean = 1.0 + 0.5 * (z.pdf(a) - z.pdf(b)) / (z.cdf(b) - z.cdf(a))
    assert abs(v["t"].mean() - mean) < 0.01


def test_sobol_is_reproducible_in_bounds_and_more_even_than_random():
    qmc = pytest.importorskip("scipy.stats.qmc")
    specs = {"a": Uniform(0.7, 1.3), "b": Uniform(0.9, 1.1), "c": Uniform(-1.0, 1.0)}
    _, s1 = draw_samples(specs, 256, seed=3, sampler="sobol")
    _, s2 = draw_samples(specs, 256, seed=3, sampler="sobol")
    _, s3 = draw_samples(specs, 256, seed=4, sampler="sobol")
    _, s64 = draw_samples(specs, 64, seed=3, sampler="sobol")
    _, r = draw_samples(specs, 256, seed=3, sampler="random")
    for p, spec in specs.items():
        np.testing.assert_array_equal(s1[p], s2[p])
        np.testing.assert_array_equal(s1[p][:64], s64[p])
        assert not np.array_equal(s1[p], s3[p])
        assert s1[p].min() >= spec.low and s1[p].max() < spec.high

    def unit(v):
        return np.column_stack([(v[p] - s.low) / (s.high - s.low) for p, s in specs.items()])

    assert qmc.discrepancy(unit(s1)) < 0.2 * qmc.discrepancy(unit(r))


# ----------------------------------------------------------------------------- campaigns

def test_reference_table_is_a_paired_campaign(reference):
    t = reference
    assert len(t) == N * len(VARIANTS)
    assert list(t["sample"]) == [i for i in range(N) for _ in VARIANTS]
    assert list(t["variant"]) == VARIANTS * N
    seeds, values = draw_samples(UNCERTAINTY, N, seed=11)
    for variant in VARIANTS:
        rows = t[t["variant"] == variant]
        np.testing.assert_array_equal(rows["seed"].to_numpy(), seeds)
        for p in UNCERTAINTY:
            np.testing.assert_array_equal(rows[p].to_numpy(), values[p])
    assert (t["status"] == "ok").all()
    # one sample flown by hand gives the campaign's numbers
    s = qr.experiments.configure(short_hover(), "oracle")
    s.parameter_error.mass_scale = values["parameter_error.mass_scale"][3]
    s.parameter_error.inertia_scale = values["parameter_error.inertia_scale"][3]
    s.wind.mean_velocity = np.asarray(short_hover().wind.mean_velocity) * \
        values["wind.mean_velocity"][3]
    s.seed = int(seeds[3])
    r = qr.experiments.run_summary(s, 0.375)
    row = t[(t["sample"] == 3) & (t["variant"] == "oracle")].iloc[0]
    assert row["rms_x"] == r["rms"]["x"] and row["max_psi"] == r["max"]["psi"]
    # the variants really differ (the oracle feeds the true disturbance forward)
    a = t[t["variant"] == "classical"]["rms_x"].to_numpy()
    b = t[t["variant"] == "oracle"]["rms_x"].to_numpy()
    assert not np.array_equal(a, b)


def test_same_table_on_other_thread_counts_and_batches(reference):
    for batch_size in (1, 5):
        with ThreadPoolExecutor(max_workers=1) as pool:
            one = monte_carlo(short_hover(), UNCERTAINTY, n=N, seed=11, variants=VARIANTS,
                              executor=pool, batch_size=batch_size, progress=False)
        pd.testing.assert_frame_equal(deterministic(one), deterministic(reference))
    other = monte_carlo(short_hover(), UNCERTAINTY, n=N, seed=12, variants=VARIANTS,
                        progress=False)
    assert not deterministic(other).equals(deterministic(reference))


def test_same_table_on_a_process_pool(reference):
    with ProcessPoolExecutor(max_workers=2, mp_context=multiprocessing.get_context("spawn")) as pool:
        table = monte_carlo(short_hover(), UNCERTAINTY, n=N, seed=11, variants=VARIANTS,
                            executor=pool, batch_size=4, progress=False)
    pd.testing.assert_frame_equal(deterministic(table), deterministic(reference))


def test_same_table_on_a_dask_local_cluster(reference):
    distributed = pytest.importorskip(
        "dask.distributed", reason="dask.distributed is not installed (pip install "
        "'dask[distributed]', in the 'test' extra): the Dask LocalCluster check is skipped")
    # worker processes, as on a real cluster (every task is pickled). The scheduler's HTTP
    # server on any free port: 8787 may be held by another run.
    http_anywhere = {"dashboard_address": "127.0.0.1:0"}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None, scheduler_kwargs=http_anywhere) as cluster, \
            distributed.Client(cluster) as client:
        table = monte_carlo(short_hover(), UNCERTAINTY, n=N, seed=11, variants=VARIANTS,
                            executor=client.get_executor(), batch_size=4, progress=False)
        # the Client itself handed in (what a multi-machine cluster is given), default batches
        direct = monte_carlo(short_hover(), UNCERTAINTY, n=N, seed=11, variants=VARIANTS,
                             executor=client, progress=False)
        assert len(client.scheduler_info()["workers"]) == 2
    pd.testing.assert_frame_equal(deterministic(table), deterministic(reference))
    pd.testing.assert_frame_equal(deterministic(direct), deterministic(reference))


# ----------------------------------------------------------------------------- the C++ batch

def batch_scenarios():
    """Runs that differ in what a batch must keep apart: variants, seeds, a decimated and a
    full log (the batch drops both), a tracking reference, a divergence."""
    out = []
    for variant, seed in [("classical", 1), ("thesis", 2), ("oracle", 3), ("none", 4),
                          ("notch", 5)]:
        s = qr.experiments.configure(short_hover(1.0), variant)
        s.seed = seed
        s.metrics_window_start = 0.25
        out.append(s)
    out[1].log_every = 7
    out[2].log_series = False
    helix = qr.Scenario.helix()
    helix.duration, helix.metrics_window_start = 1.0, 0.5
    out.append(helix)
    fragile = short_hover(1.0)
    fragile.max_position_error = 0.01  # trips the divergence check within the run
    fragile.metrics_window_start = 0.0
    out.append(fragile)
    return out


def same_float(a, b):
    return a == b or (math.isnan(a) and math.isnan(b))


def test_batch_equals_per_scenario_simulate_bit_for_bit():
    scenarios = batch_scenarios()
    results = qr.simulate_batch(scenarios)
    assert len(results) == len(scenarios)
    for s, r in zip(scenarios, results):
        log = qr.simulate(s)
        expected = "diverged" if log.diverged else "completed"
        assert r.status == expected and r.diverged == log.diverged
        assert (r.steps, r.message, r.allocation_fallbacks, r.hover_reference) == \
            (log.steps, log.message, log.allocation_fallbacks, log.hover_reference)
        assert r.divergence_time == log.divergence_time
    # bit for bit: every metric of every run equals simulate()'s (no tolerance)
    for s, r in zip(scenarios, results):
        log = qr.simulate(s)
        if log.diverged:
            continue
        m = log.metrics()
        assert r.metrics.rms == m.rms and r.metrics.max == m.max
        assert same_float(r.metrics.xy_hull_area, m.xy_hull_area)
        assert same_float(r.metrics.xy_ellipse_area, m.xy_ellipse_area)
        assert (r.metrics.window_start, r.metrics.samples) == (m.window_start, m.samples)
    assert results[-1].status == "diverged" and results[-1].steps < scenarios[-1].steps()
    assert math.isnan(results[5].metrics.xy_hull_area)  # the helix is not a hover run
    # the scenarios given are not changed (the batch flies its own metrics-only copies)
    assert scenarios[1].log_series and scenarios[1].log_every == 7
    # what monte_carlo tabulates from a batch run is run_summary's dict, number for number
    from quadrobust.monte_carlo import result_summary
    for s, r in zip(scenarios[:5], results[:5]):
        assert result_summary(r, 0.25) | {"wall_seconds": 0} == \
            qr.experiments.run_summary(s, 0.25) | {"wall_seconds": 0}
    # results pickle (a Dask task can return them as they are)
    import pickle
    back = pickle.loads(pickle.dumps(results[0]))
    assert (back.status, back.steps, back.metrics.rms) == \
        (results[0].status, results[0].steps, results[0].metrics.rms)


def test_a_bad_scenario_in_a_batch_is_reported_with_its_index():
    good = short_hover(0.5)
    good.metrics_window_start = 0.1
    bad = short_hover(0.5)
    bad.parameter_error.inertia_scale = -0.5
    results = qr.simulate_batch([good, bad, good])
    assert [r.status for r in results] == ["completed", "invalid", "completed"]
    assert results[1].message.startswith("scenarios[1]: ParameterError.inertia_scale (-0.5) "
                                         "must be"), results[1].message
    assert results[1].steps == 0
    assert results[0].metrics.rms == results[2].metrics.rms == qr.simulate(good).metrics().rms
    with pytest.raises(ValueError, match=r"^scenarios\[1\]: ParameterError.inertia_scale \(-0.5\)"):
        qr.simulate_batch([good, bad, good], check_first=True)
    assert qr.simulate_batch([]) == []


def test_a_batch_of_short_runs_stops_on_ctrl_c():
    import signal
    import threading
    import time

    # 0.5 s runs (500 steps) never reach the loop's own poll (every 4096 steps): the batch
    # polls between runs. 2000 runs are ~1.5 s of CPU; the interrupt comes after 0.1 s.
    scenarios = [short_hover(0.5)] * 2000
    timer = threading.Timer(0.1, signal.raise_signal, (signal.SIGINT,))
    t0 = time.thread_time()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            qr.simulate_batch(scenarios)
    finally:
        timer.cancel()
    # the batch's own CPU (this thread's): it stopped early, it was not run to its end
    assert time.thread_time() - t0 < 0.6


def test_function_variants_and_divergence_are_rows():
    def fragile(s):
        s.max_position_error = 0.05  # a tight bound: the heavier samples trip it
        return s

    variants = {"nominal": lambda s: s, "fragile": fragile}
    uncertainty = {"parameter_error.mass_scale": Uniform(0.7, 1.3),
                   # normal(0.8, 0.5) gives negative inertia scales: samples that cannot fly
                   "parameter_error.inertia_scale": Normal(0.8, 0.5)}
    t = monte_carlo(short_hover(), uncertainty, n=24, seed=2, variants=variants, progress=False)
    assert len(t) == 48
    invalid = t["status"].str.startswith("invalid: ")
    diverged = ~invalid & (t["status"] != "ok")
    negative = t["parameter_error.inertia_scale"] <= 0
    assert (invalid == negative).all() and invalid.any()
    assert t.loc[invalid, "status"].str.contains("inertia_scale").all()
    assert t.loc[diverged, "status"].str.startswith("diverged").all()
    assert diverged[t["variant"] == "fragile"].any()
    assert not diverged[t["variant"] == "nominal"].any()
    assert t.loc[invalid | diverged, "rms_x"].isna().all()
    assert t.loc[~invalid & ~diverged, "rms_x"].notna().all()
    s = summarize(t, metrics=["rms_x"], n_boot=200)
    frag = s[s["variant"] == "fragile"].iloc[0]
    n_invalid = int(invalid[t["variant"] == "fragile"].sum())
    n_div = int(diverged[t["variant"] == "fragile"].sum())
    assert frag["n_invalid"] == n_invalid and frag["n_diverged"] == n_div
    assert frag["divergence_rate"] == n_div / (24 - n_invalid)
    assert frag["n_ok"] == 24 - n_invalid - n_div


# ----------------------------------------------------------------------------- files, resume

def test_streamed_csv_is_the_table_and_reads_back_exactly(tmp_path, reference):
    out = tmp_path / "mc.csv"
    t = monte_carlo(short_hover(), UNCERTAINTY, n=N, seed=11, variants=VARIANTS, out=out,
                    progress=False)
    back = read_table(out)
    pd.testing.assert_frame_equal(back, t, check_dtype=False)
    pd.testing.assert_frame_equal(deterministic(back), deterministic(reference), check_dtype=False)
    record = json.loads((tmp_path / "mc.csv.campaign.json").read_text())
    assert record["seed"] == 11 and record["n"] == N and list(record["variants"]) == VARIANTS


def test_resume_after_interruption_gives_the_uninterrupted_table(tmp_path, reference):
    out = tmp_path / "mc.csv"
    # interrupted after the first 6 samples ... (sample i does not depend on n)
    monte_carlo(short_hover(), UNCERTAINTY, n=6, seed=11, variants=VARIANTS, out=out,
                progress=False)
    lines = out.read_text().splitlines(keepends=True)
    # ... the last row lost and the one before it cut mid-line by the kill
    out.write_text("".join(lines[:-2]) + lines[-2][: len(lines[-2]) // 2])
    kept = read_table(out)
    assert len(kept) == 2 * 6 - 2
    resumed = monte_carlo(short_hover(), UNCERTAINTY, n=N, seed=11, variants=VARIANTS, out=out,
                          progress=False)
    pd.testing.assert_frame_equal(deterministic(resumed), deterministic(reference),
                                  check_dtype=False)
    pd.testing.assert_frame_equal(deterministic(read_table(out)), deterministic(reference),
                                  check_dtype=False)
    # the kept rows were not flown again: their wall times are the first run's
    merged = kept.merge(resumed, on=["sample", "variant"], suffixes=("_kept", "_now"))
    assert len(merged) == len(kept)
    assert (merged["wall_seconds_kept"] == merged["wall_seconds_now"]).all()
    # a finished campaign resumed runs nothing and leaves the same file
    before = out.read_text()
    again = monte_carlo(short_hover(), UNCERTAINTY, n=N, seed=11, variants=VARIANTS, out=out,
                        progress=False)
    assert out.read_text() == before
    pd.testing.assert_frame_equal(again, resumed, check_dtype=False)


def test_out_formats(tmp_path):
    with pytest.raises(ValueError, match=r"must end in \.csv or \.parquet"):
        monte_carlo(short_hover(1.0), {}, n=1, out=tmp_path / "mc.json")
    with pytest.raises(ValueError, match="does not exist"):
        monte_carlo(short_hover(1.0), {}, n=1, out=tmp_path / "no" / "mc.csv")
    with pytest.raises(ValueError, match=r"max_in_flight \(0\)"):
        monte_carlo(short_hover(1.0), {}, n=1, max_in_flight=0)


def test_parquet_without_pyarrow_is_refused_before_any_run(tmp_path):
    import importlib.util
    if importlib.util.find_spec("pyarrow") is not None:
        pytest.skip("pyarrow is installed")
    with pytest.raises(ValueError, match="needs pyarrow"):
        monte_carlo(short_hover(1.0), {}, n=1, out=tmp_path / "mc.parquet")
    assert list(tmp_path.iterdir()) == []


def test_parquet_table_streams_and_resumes(tmp_path, reference):
    pytest.importorskip("pyarrow")
    out = tmp_path / "mc.parquet"
    monte_carlo(short_hover(), UNCERTAINTY, n=5, seed=11, variants=VARIANTS, out=out,
                progress=False)
    assert out.exists() and not (tmp_path / "mc.parquet.partial.csv").exists()
    t = monte_carlo(short_hover(), UNCERTAINTY, n=N, seed=11, variants=VARIANTS, out=out,
                    progress=False)
    pd.testing.assert_frame_equal(deterministic(read_table(out)), deterministic(reference),
                                  check_dtype=False)
    pd.testing.assert_frame_equal(deterministic(t), deterministic(reference), check_dtype=False)


class InterruptedPool(ThreadPoolExecutor):
    """A pool where Ctrl-C arrives while the campaign submits its k-th task."""

    def __init__(self, k):
        super().__init__(max_workers=2)
        self.k, self.calls = k, 0

    def submit(self, *args, **kwargs):
        self.calls += 1
        if self.calls == self.k:
            raise KeyboardInterrupt
        return super().submit(*args, **kwargs)


def test_ctrl_c_keeps_the_finished_rows_and_resume_completes(tmp_path, reference):
    out = tmp_path / "mc.csv"
    with InterruptedPool(k=9) as pool, pytest.warns(qr.SweepInterrupted, match="interrupted"):
        part = monte_carlo(short_hover(), UNCERTAINTY, n=N, seed=11, variants=VARIANTS, out=out,
                           executor=pool, max_in_flight=3, batch_size=1, progress=False)
    assert part.attrs["interrupted"] and 0 < len(part) <= 8  # 8 one-run tasks went in before it
    pd.testing.assert_frame_equal(deterministic(part),
                                  deterministic(reference.merge(part[["sample", "variant"]])),
                                  check_dtype=False)
    assert len(read_table(out)) == len(part)
    done = monte_carlo(short_hover(), UNCERTAINTY, n=N, seed=11, variants=VARIANTS, out=out,
                       progress=False)
    assert not done.attrs["interrupted"]
    pd.testing.assert_frame_equal(deterministic(done), deterministic(reference), check_dtype=False)


def test_resume_refuses_a_different_campaign(tmp_path):
    out = tmp_path / "mc.csv"
    base = short_hover(1.0)
    monte_carlo(base, UNCERTAINTY, n=3, seed=11, variants=VARIANTS, out=out, progress=False)
    before = out.read_text()
    changed = dict(UNCERTAINTY, **{"parameter_error.mass_scale": Uniform(0.8, 1.2)})
    with pytest.raises(ValueError, match=r"different campaign.*uncertainty "
                                         r"'parameter_error.mass_scale'.*0\.8"):
        monte_carlo(base, changed, n=3, seed=11, variants=VARIANTS, out=out)
    with pytest.raises(ValueError, match="different campaign.*seed 11 vs now 12"):
        monte_carlo(base, UNCERTAINTY, n=3, seed=12, variants=VARIANTS, out=out)
    with pytest.raises(ValueError, match=r"variants \['classical', 'oracle'\] vs now"):
        monte_carlo(base, UNCERTAINTY, n=3, seed=11, variants=["classical"], out=out)
    longer = short_hover(1.2)
    with pytest.raises(ValueError, match="variant 'classical' flies a different scenario"):
        monte_carlo(longer, UNCERTAINTY, n=3, seed=11, variants=VARIANTS, out=out,
                    window_start=0.25)
    with pytest.raises(ValueError, match="holds samples up to 2; n"):
        monte_carlo(base, UNCERTAINTY, n=2, seed=11, variants=VARIANTS, out=out)
    assert out.read_text() == before  # refused before touching the file
    reseeded = short_hover(1.0)
    reseeded.seed = 99  # every run's seed is drawn, so the base's own seed is not the campaign's
    assert len(monte_carlo(reseeded, UNCERTAINTY, n=3, seed=11, variants=VARIANTS, out=out,
                           progress=False)) == 6
    assert out.read_text() == before
    (tmp_path / "mc.csv.campaign.json").unlink()
    with pytest.raises(ValueError, match="has no campaign record"):
        monte_carlo(base, UNCERTAINTY, n=3, seed=11, variants=VARIANTS, out=out)
    # resume=False starts over
    t = monte_carlo(base, UNCERTAINTY, n=2, seed=12, variants=VARIANTS, out=out, resume=False,
                    progress=False)
    assert len(read_table(out)) == len(t) == 4


# ----------------------------------------------------------------------------- statistics

def test_bootstrap_ci_covers_the_true_mean_at_the_nominal_rate():
    rng = np.random.Generator(np.random.PCG64(2024))
    reps, n, mu = 1000, 50, 3.0
    covered = 0
    for _ in range(reps):
        x = rng.normal(mu, 2.0, size=n)
        lo, hi = bootstrap_mean_ci(x, 0.95, n_boot=1000, rng=rng)
        covered += lo <= mu <= hi
    # binomial sd of the count at 95 %: sqrt(1000 * 0.95 * 0.05) = 6.9; the percentile
    # bootstrap at n = 50 undercovers by ~1 point, so 3.5 sd around 94.5 %
    assert 920 <= covered <= 969, covered
    # a 50 % interval covers about half the time: the level is honoured, not just "wide"
    covered50 = sum(
        (lambda lo_hi: lo_hi[0] <= mu <= lo_hi[1])(
            bootstrap_mean_ci(rng.normal(mu, 2.0, size=n), 0.5, n_boot=500, rng=rng))
        for _ in range(400))
    assert 160 <= covered50 <= 240, covered50


def test_bootstrap_is_seeded():
    x = np.arange(30.0)
    assert bootstrap_mean_ci(x, rng=4) == bootstrap_mean_ci(x, rng=4)
    assert bootstrap_mean_ci(x, rng=4) != bootstrap_mean_ci(x, rng=5)
    assert all(math.isnan(v) for v in bootstrap_mean_ci([1.0]))


@pytest.mark.parametrize("k, n, ci", [(0, 10, 0.95), (3, 10, 0.95), (10, 10, 0.95),
                                      (17, 400, 0.9), (250, 1000, 0.99)])
def test_wilson_interval_matches_scipy(k, n, ci):
    stats = pytest.importorskip("scipy.stats")
    expected = stats.binomtest(k, n).proportion_ci(confidence_level=ci, method="wilson")
    lo, hi = wilson_interval(k, n, ci)
    assert lo == pytest.approx(expected.low, abs=1e-12)
    assert hi == pytest.approx(expected.high, abs=1e-12)


def test_wilson_interval_closed_form_at_zero():
    z = 1.959963984540054
    lo, hi = wilson_interval(0, 20)
    assert lo == 0.0 and hi == pytest.approx(z * z / (20 + z * z), rel=1e-12)
    with pytest.raises(ValueError, match="0 <= k"):
        wilson_interval(5, 3)


def test_summary_of_a_known_table():
    t = pd.DataFrame({"sample": range(6), "variant": ["a"] * 4 + ["b"] * 2,
                      "status": ["ok", "ok", "diverged at t = 1 s", "invalid: x", "ok", "ok"],
                      "rms_x": [1.0, 3.0, math.nan, math.nan, 2.0, 2.0]})
    s = summarize(t, metrics=["rms_x"], n_boot=100, quantiles=(0.5,)).set_index("variant")
    assert s.loc["a", "mean"] == 2.0 and s.loc["a", "median"] == 2.0 and s.loc["a", "q50"] == 2.0
    assert s.loc["a", "n_ok"] == 2 and s.loc["a", "n_invalid"] == 1
    assert s.loc["a", "divergence_rate"] == pytest.approx(1 / 3)
    assert (s.loc["a", "divergence_ci_low"], s.loc["a", "divergence_ci_high"]) == \
        wilson_interval(1, 3)
    assert s.loc["b", "mean_ci_low"] == s.loc["b", "mean_ci_high"] == 2.0
    again = summarize(t, metrics=["rms_x"], n_boot=100, quantiles=(0.5,)).set_index("variant")
    pd.testing.assert_frame_equal(s, again)
    with pytest.raises(ValueError, match=r"metric \('rms_q'\) is not a column"):
        summarize(t, metrics=["rms_q"])


# ----------------------------------------------------------------------------- figures

def test_figures_are_labelled(reference):
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = plot_metric_distribution(reference, "rms_x", fig=Figure())
    ax = fig.axes[0]
    assert ax.get_xlabel() == "rms_x" and "fraction" in ax.get_ylabel()
    assert [t.get_text().split(" ")[0] for t in ax.get_legend().get_texts()] == VARIANTS
    hist = plot_metric_distribution(reference, "rms_x", fig=Figure(), kind="hist")
    assert hist.axes[0].get_ylabel() == "runs"
    fig = plot_metric_vs_parameters(reference, "rms_x", parameters=list(UNCERTAINTY),
                                       fig=Figure(layout="constrained"))
    shown = [a for a in fig.axes if a.get_visible()]
    # a Scale path's column is the factor, and its axis says so
    assert [a.get_xlabel() for a in shown] == ["parameter_error.mass_scale",
                                               "parameter_error.inertia_scale",
                                               "wind.mean_velocity (x base)"]
    assert shown[0].get_ylabel() == "rms_x"
    assert len(shown[0].collections) == len(VARIANTS)
    with pytest.raises(ValueError, match=r"metric \('nope'\) is not a column"):
        plot_metric_distribution(reference, "nope", fig=Figure())


# ----------------------------------------------------------------------------- CLI

def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "quadrobust", "montecarlo", *args],
                          capture_output=True, text=True, cwd=cwd)


def test_cli_writes_the_table_and_summary(tmp_path):
    out, summary = tmp_path / "mc.csv", tmp_path / "summary.csv"
    r = cli("hover", "--n", "6", "--seed", "3", "--duration", "1",
            "--uncertain", "parameter_error.mass_scale=uniform(0.7,1.3)",
            "--uncertain", "wind.mean_velocity=scale(normal(1,0.2))",
            "--variants", "classical,oracle", "--out", str(out), "--summary", str(summary))
    assert r.returncode == 0, r.stderr
    assert "12 runs" in r.stdout
    table = read_table(out)
    expected = monte_carlo(short_hover(1.0), {"parameter_error.mass_scale": Uniform(0.7, 1.3),
                                              "wind.mean_velocity": Scale(Normal(1, 0.2))},
                           n=6, seed=3, variants=["classical", "oracle"], progress=False)
    pd.testing.assert_frame_equal(deterministic(table), deterministic(expected), check_dtype=False)
    s = pd.read_csv(summary)
    assert set(s["variant"]) == {"classical", "oracle"} and "mean_ci_low" in s.columns


@pytest.mark.parametrize("args, message", [
    (["--uncertain", "parameter_error.mass_scale=uniform(1.3,0.7)"],
     "'parameter_error.mass_scale': Uniform low (1.3) must be < high"),
    (["--uncertain", "parameter_error.nope=uniform(0,1)"], "has no field 'nope'"),
    (["--uncertain", "parameter_error.mass_scale"], "must look like PATH=SPEC"),
    (["--variants", "classical,bogus"], "'bogus' must be one of"),
    (["--seed", "-3"], "monte_carlo seed (-3)"),
])
def test_cli_bad_input_exits_2_with_one_line(tmp_path, args, message):
    r = cli("hover", "--n", "2", "--duration", "1", "--out", str(tmp_path / "mc.csv"), *args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert message in lines[-1], r.stderr
    if "PATH=SPEC" not in message:  # argparse prints its usage line first
        assert len(lines) == 1 and lines[0].startswith("quadrobust: error: ")
    assert not (tmp_path / "mc.csv").exists()
