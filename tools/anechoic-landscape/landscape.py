#!/usr/bin/env python3
"""Why the noise-free synthetic recovery bar of issue 3 is hard: a reproducible study.

The test setting of `crates/primo-anechoic/tests/synthetic.rs` in the harmonic domain of one
cycle: 3 sources with K harmonics (amplitude U(0.2, 1) / h, random phase), 20 channels, weights
U(-1, 1), delays U(-P/3, P/3). Model: X_ik = sum_j w_ij exp(-i k theta_ij) S_jk.

Needs only numpy. Subcommands (each prints one line per seed):

  identifiability K   Jacobian singular values at the truth: exactly 6 zeros (scale and shift of
                      each source), so the truth is an isolated minimum.
  basin K             Levenberg-Marquardt over all parameters from the truth with every
                      parameter perturbed by eps (delays by eps periods): returns per eps.
  starts K N          N random source starts, alternating fit (per-source global delay search,
                      least-squares sources) then LM: best VAF and source correlations.
  channel-starts K N  Starts from triples of channels (ranked by how well they explain all
                      channels as single delayed copies); each run alternates an exact joint
                      grid search over the 3 delays of every channel with LM (variable
                      projection). The best N triples are run.

Measured (2026-12-14, seeds 1-6; numpy's generator, so not the Rust test's exact data):
- identifiability 5: exactly 6 zero singular values on every seed (smallest non-zero
  0.0025-0.075, largest 8.6-10.9); identifiability 10: the same (0.0063-0.23, 12.7-14.4).
- basin 5: back to the truth 10/10 from 2 % perturbations, 4-6/10 from 5 %, 0/10 from 10 %.
- channel-starts 5 30: VAF 99.74-99.96 % on every seed (the VAF bar is met), but the sources
  are recovered (all correlations >= 0.99) on 1 of 6 seeds; the others end in local minima
  with correlations down to 0.71 (on seed 1, 30 more iterations change nothing).
- channel-starts 10 30 (10 harmonics instead of 5): sources recovered on 5 of 6 seeds
  (correlations >= 0.9999, VAF >= 99.97 %); seed 6 ends at VAF 97.8 %.
- starts 5 100: never reaches the truth (best VAF 98.8-99.5 %, correlations 0.80-0.97).

The Rust fit's `Init::ChannelStarts` (crates/primo-anechoic/src/starts.rs) is this
channel-start method plus source hops (re-seeding one or two sources from the channels of the
residual the others leave) from the three best distinct minima. On the Rust test's generator
with 10 harmonics it recovers the sources on 20 of 20 seeds; with 5 harmonics still on none
of seeds 1-3 (VAF 99.8-99.9 %).
"""
import itertools
import sys

import numpy as np

M, J = 20, 3


def make(k_n, seed, frac=1 / 3):
    rng = np.random.default_rng(seed)
    amp = rng.uniform(0.2, 1, (J, k_n)) / np.arange(1, k_n + 1)
    s = amp * np.exp(1j * rng.uniform(0, 2 * np.pi, (J, k_n)))
    w = rng.uniform(-1, 1, (M, J))
    t = rng.uniform(-frac, frac, (M, J))  # in periods
    om = 2 * np.pi * np.arange(1, k_n + 1)
    return w, t, s, om


def model(w, t, s, om):
    return np.einsum("mjk,jk->mk", w[:, :, None] * np.exp(-1j * om * t[:, :, None]), s)


def jacobian(w, t, s, om):
    m_n, j_n = w.shape
    k_n = len(om)
    e = np.exp(-1j * om * t[:, :, None])
    a = m_n * j_n
    jc = np.zeros((m_n, k_n, 2 * a + 2 * j_n * k_n), complex)
    for i in range(m_n):
        for j in range(j_n):
            jc[i, :, i * j_n + j] = e[i, j] * s[j]
            jc[i, :, a + i * j_n + j] = -1j * om * w[i, j] * e[i, j] * s[j]
    for j in range(j_n):
        for k in range(k_n):
            jc[:, k, 2 * a + j * k_n + k] = w[:, j] * e[:, j, k]
            jc[:, k, 2 * a + j_n * k_n + j * k_n + k] = 1j * w[:, j] * e[:, j, k]
    jc = jc.reshape(m_n * k_n, -1)
    return np.vstack([jc.real, jc.imag])


def lm(x, om, w, t, s, iters=300):
    """Levenberg-Marquardt over all weights, delays and source harmonics."""
    m_n, j_n = w.shape
    k_n = len(om)
    a = m_n * j_n

    def unpack(p):
        q = p[2 * a:]
        return (p[:a].reshape(m_n, j_n), p[a:2 * a].reshape(m_n, j_n),
                (q[:j_n * k_n] + 1j * q[j_n * k_n:]).reshape(j_n, k_n))

    def res(p):
        r = x - model(*unpack(p), om)
        return np.concatenate([r.real.ravel(), r.imag.ravel()])

    p = np.concatenate([w.ravel(), t.ravel(), s.real.ravel(), s.imag.ravel()])
    r = res(p)
    cost = r @ r
    lam = 1e-3
    for _ in range(iters):
        jm = -jacobian(*unpack(p), om)
        g = jm.T @ r
        h = jm.T @ jm
        while True:
            dp = -np.linalg.solve(h + lam * (np.diag(np.diag(h)) + 1e-9 * np.eye(len(p))), g)
            r2 = res(p + dp)
            if r2 @ r2 < cost:
                p, r, cost = p + dp, r2, r2 @ r2
                lam = max(lam / 3, 1e-12)
                break
            lam *= 4
            if lam > 1e10:
                break
        if lam > 1e10:
            break
    return cost, unpack(p)


def corrs(s, s_true):
    """Per true source: best |correlation| with an estimated source over all shifts."""
    k_n = s.shape[1]
    th = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    e = np.exp(-1j * np.outer(th, np.arange(1, k_n + 1)))
    out = []
    for st in s_true:
        out.append(max(
            np.abs(((st.conj() * se)[None] * e).sum(1).real).max()
            / np.linalg.norm(st) / np.linalg.norm(se) for se in s))
    return [round(float(c), 4) for c in out]


def alternate(x, om, s, iters=60, grid_n=256):
    """Per source in turn, global 1-D delay search; then least-squares sources."""
    m_n, k_n = x.shape
    th = np.arange(grid_n) / grid_n
    z = np.exp(-1j * np.outer(om, th))
    w = np.zeros((m_n, J))
    t = np.zeros((m_n, J))
    e = np.exp(-1j * om * t[:, :, None])
    for _ in range(iters):
        for _sweep in range(2):
            for j in range(J):
                r = x - np.einsum("mlk,lk->mk", w[:, :, None] * e, s) + w[:, j, None] * e[:, j] * s[j]
                c = ((np.conj(r) * s[j]) @ z).real
                g = np.argmax(c ** 2, axis=1)
                w[:, j] = c[np.arange(m_n), g] / (np.abs(s[j]) ** 2).sum()
                t[:, j] = th[g]
                e[:, j] = z[:, g].T
        s = sources(x, om, w, t)
        n = np.linalg.norm(s, axis=1)
        s /= n[:, None]
        w *= n[None, :]
    return w, t, s


def sources(x, om, w, t):
    a = w[:, :, None] * np.exp(-1j * om * t[:, :, None])
    return np.stack([np.linalg.lstsq(a[:, :, k], x[:, k], rcond=None)[0]
                     for k in range(x.shape[1])], 1)


def exact_delays(x, om, s, grid_n=48):
    """Per channel, the best 3 delays on a grid (weights by least squares for each triple)."""
    grid = np.arange(grid_n) / grid_n
    v = s[:, :, None] * np.exp(-1j * np.outer(om, grid))[None]
    d = np.einsum("jkg,lkh->jlgh", v.conj(), v).real
    b = np.einsum("jkg,ik->ijg", v.conj(), x).real
    idx = [a.ravel() for a in np.meshgrid(*[np.arange(grid_n)] * J, indexing="ij")]
    gram = np.empty((idx[0].size, J, J))
    for j in range(J):
        for l in range(J):
            gram[:, j, l] = d[j, l, idx[j], idx[l]]
    inv = np.linalg.inv(gram + 1e-9 * np.eye(J))
    w = np.zeros((x.shape[0], J))
    t = np.zeros((x.shape[0], J))
    for i in range(x.shape[0]):
        bb = np.stack([b[i, j, idx[j]] for j in range(J)], 1)
        ww = np.einsum("njl,nl->nj", inv, bb)
        n = np.argmax((ww * bb).sum(1))
        w[i] = ww[n]
        t[i] = [grid[idx[j][n]] for j in range(J)]
    return w, t


def variable_projection(x, om, s, iters=6):
    for _ in range(iters):
        w, t = exact_delays(x, om, s)
        cost, (w, t, s) = lm(x, om, w, t, sources(x, om, w, t), iters=60)
    return cost, s


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    cmd, k_n = sys.argv[1], int(sys.argv[2])
    n = int(sys.argv[3]) if len(sys.argv) > 3 else 8
    for seed in range(1, 7):
        w, t, s, om = make(k_n, seed)
        x = model(w, t, s, om)
        tot = (np.abs(x) ** 2).sum()
        rng = np.random.default_rng(100 + seed)
        if cmd == "identifiability":
            sv = np.linalg.svd(jacobian(w, t, s, om), compute_uv=False)
            print(f"seed {seed}: {int((sv < 1e-9 * sv[0]).sum())} zero singular values, "
                  f"smallest non-zero {sv[sv >= 1e-9 * sv[0]][-1]:.4f}, largest {sv[0]:.3f}")
        elif cmd == "basin":
            out = []
            for eps in [0.02, 0.05, 0.1, 0.2]:
                ok = 0
                for _ in range(10):
                    p = rng.normal(size=s.shape) + 1j * rng.normal(size=s.shape)
                    s0 = s + eps * np.linalg.norm(s, axis=1, keepdims=True) * p / np.linalg.norm(p, axis=1, keepdims=True)
                    cost, (_, _, s1) = lm(x, om, w * (1 + eps * rng.normal(size=w.shape)),
                                          t + eps * rng.normal(size=t.shape), s0)
                    ok += min(corrs(s1, s)) > 0.99 and 1 - cost / tot > 0.995
                out.append(f"eps {eps}: {ok}/10")
            print(f"seed {seed}: back to the truth: " + ", ".join(out))
        elif cmd == "starts":
            runs = []
            for _ in range(n):
                s0 = rng.normal(size=(J, k_n)) + 1j * rng.normal(size=(J, k_n))
                wa, ta, sa = alternate(x, om, s0)
                runs.append(((np.abs(x - model(wa, ta, sa, om)) ** 2).sum(), wa, ta, sa))
            runs.sort(key=lambda r: r[0])
            cost, (_, _, s1) = lm(x, om, *runs[0][1:])
            print(f"seed {seed}: best of {n}: vaf {1 - cost / tot:.5f}, correlations {corrs(s1, s)}")
        elif cmd == "channel-starts":
            xn = x / np.linalg.norm(x, axis=1, keepdims=True)
            th = np.linspace(0, 1, 360, endpoint=False)
            e = np.exp(-1j * np.outer(th, om))
            c = np.array([np.abs(((xn[a].conj()[None] * xn)[:, None, :] * e[None]).sum(2).real).max(1) ** 2
                          for a in range(M)])
            triples = sorted(itertools.combinations(range(M), J),
                             key=lambda tr: -c[:, list(tr)].max(1).sum())[:n]
            best = min((variable_projection(x, om, x[list(tr)].copy()) for tr in triples),
                       key=lambda r: r[0])
            print(f"seed {seed}: best of {n} channel starts: vaf {1 - best[0] / tot:.5f}, "
                  f"correlations {corrs(best[1], s)}")
        else:
            sys.exit(f"unknown subcommand {cmd!r}; see the module docstring")


if __name__ == "__main__":
    main()
