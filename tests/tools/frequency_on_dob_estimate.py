"""Runs the SignalFrequencyEstimator over the position DOB's own disturbance estimate from
the simulator (Scenario.hover(): eq 8.1, w0 = 15 rad/s, 10 equal harmonics) and prints
the estimate's error, the lock ratio and the time locked, for the classical Q and the
thesis bank, one to five notches. A measurement, not a test: the figures go to the report.

    PYTHONPATH=build/<dir>/python python tests/tools/frequency_on_dob_estimate.py
"""

import numpy as np

import quadrobust as q


def settle_time(t, w, truth=15.0, band=0.75):
    outside = np.nonzero(np.abs(w - truth) >= band)[0]
    return 0.0 if outside.size == 0 else float(t[outside[-1]] + (t[1] - t[0]))


def main():
    found = {}
    for n_bandpass in (0, 5):
        scenario = q.Scenario.hover()
        scenario.duration = 20.0
        scenario.position_dob.q.n_bandpass = n_bandpass
        log = q.simulate(scenario)
        d_hat = np.asarray(log.disturbance_estimate)[:, :3]
        t = np.asarray(log.time)
        steady = t >= 10.0
        print(f"position DOB Q n_bandpass = {n_bandpass} ({'classical' if n_bandpass == 0 else 'thesis bank'}),"
              f" DOB estimate offsets {d_hat[steady].mean(0).round(2)} m/s^2")
        for harmonics in (1, 2, 3, 5):
            params = q.SignalFrequencyEstimatorParams(initial_frequency=12.0, n_harmonics=harmonics)
            out = q.SignalFrequencyEstimator(params, log.dt).track(d_hat)
            w = out["frequency"]
            rms = np.sqrt(np.mean((w[steady] - 15.0) ** 2))
            found[(n_bandpass, harmonics)] = (rms, out["locked"][steady].mean())
            print(f"   n_harmonics {harmonics}: mean {w[steady].mean():6.3f} rad/s, RMS error {rms:.3f} rad/s,"
                  f" within 5 % for good after {settle_time(t, w):5.2f} s, lock ratio {out['lock_ratio'][steady].mean():.2f},"
                  f" locked {100 * out['locked'][steady].mean():3.0f} % of t >= 10 s")


    # What the README states from this tool: the estimator locks on the classical DOB's
    # estimate with 3 harmonic notches (and is accurate there), and never on the thesis
    # bank's own estimate.
    problems = []
    rms, locked = found[(0, 3)]
    if not (locked >= 0.9 and rms <= 0.2):
        problems.append(f"classical, 3 notches: locked {locked:.0%}, RMS {rms:.3f} rad/s "
                        "(stated: locked >= 90 %, RMS <= 0.2)")
    for harmonics in (1, 2, 3, 5):
        if found[(5, harmonics)][1] >= 0.1:
            problems.append(f"thesis bank, {harmonics} notches: locked {found[(5, harmonics)][1]:.0%} "
                            "(stated: it does not lock)")
    if problems:
        raise SystemExit("frequency_on_dob_estimate: " + "; ".join(problems))
    return found


if __name__ == "__main__":
    main()
