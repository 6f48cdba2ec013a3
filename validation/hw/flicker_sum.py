"""Generator for validation/hw/flicker_sum.csv: the closed-form Allan
deviation of the gyro's flicker model (a sum of first-order Gauss-Markov
processes, equal variance B^2 ln(r)/pi, time constants geometric over the
band) relative to the flicker floor 0.664 B, for the default band and for
alternatives. Uses numpy only (version printed in the CSV header).

Closed form for one Gauss-Markov process of variance s2 and time constant T
(IEEE Std 952-1997, Annex C):
    AVAR(tau) = (2 s2 T / tau) [1 - (T / 2 tau)(3 - 4 exp(-tau/T) + exp(-2 tau/T))]

Run: python validation/hw/flicker_sum.py > validation/hw/flicker_sum.csv
"""

import numpy as np

FLOOR = np.sqrt(2.0 * np.log(2.0) / np.pi)


def poles(tmin, tmax, per_decade):
    n = int(round(np.log10(tmax / tmin) * per_decade)) + 1
    taus = np.geomspace(tmin, tmax, n)
    ln_r = np.log(tmax / tmin) / (n - 1)
    return taus, ln_r / np.pi  # variance per unit B^2


def ratio(tau, tmin, tmax, per_decade):
    taus, var = poles(tmin, tmax, per_decade)
    x = tau[:, None] / taus[None, :]
    av = 2 * var * taus / tau[:, None] * (1 - taus / (2 * tau[:, None]) * (3 - 4 * np.exp(-x) + np.exp(-2 * x)))
    return np.sqrt(av.sum(axis=1)) / FLOOR


if __name__ == "__main__":
    tau = np.geomspace(1.0, 1e4, 41)
    cases = [(0.3, 3e4, 1.5), (0.3, 3e4, 1.0), (0.3, 3e4, 3.0), (1.0, 1e4, 1.5)]
    print(f"# numpy {np.__version__}; columns: tau_s, then ADEV/(0.664 B) for band (tmin, tmax, poles/decade)")
    print("tau_s," + ",".join(f"band_{a}_{b:g}_{c}" for a, b, c in cases))
    cols = [ratio(tau, *c) for c in cases]
    for i, t in enumerate(tau):
        print(f"{t:.4f}," + ",".join(f"{c[i]:.5f}" for c in cols))
    m = (tau >= 10) & (tau <= 3000)
    for c, col in zip(cases, cols):
        print(f"# band {c}: min {col[m].min():.4f} max {col[m].max():.4f} over 10..3000 s")
