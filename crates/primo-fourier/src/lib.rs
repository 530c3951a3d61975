//! The FFTs of primo's training: forward and inverse complex transforms of one length, planned
//! once (rustfft's planner picks AVX, SSE or scalar code at run time), with the real-signal
//! helpers the anechoic fit uses.
//!
//! For a real signal `x` of `len` samples, `X_f = sum_t x_t exp(-2 pi i f t / len)`. The anechoic
//! model keeps only the positive frequencies `f = 1..=half()` with `half() = (len - 1) / 2`
//! (no DC, no Nyquist): a band-limited zero-mean signal is then `x_t = (1 / len) sum_f 2 Re(X_f
//! exp(2 pi i f t / len))`, which [`Fourier::inverse_half`] evaluates, and a cross-spectrum `p_f`
//! gives the correlation at every integer lag in one inverse transform ([`Fourier::correlate`]).
//!
//! Why a crate of its own: rustfft is generic over the float type, and the planner instantiates
//! every butterfly of every instruction set (two thirds of the LLVM IR of the anechoic fit). Here
//! it is instantiated once, behind non-generic functions, so the crates that use it, and their
//! test builds, do not compile it again.

pub use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// Forward and inverse complex FFTs of one length, and scratch space.
pub struct Fourier {
    /// The transform length (samples).
    pub len: usize,
    forward: Arc<dyn Fft<f64>>,
    inverse: Arc<dyn Fft<f64>>,
    buf: Vec<Complex64>,
    scratch: Vec<Complex64>,
}

impl Fourier {
    /// Plans both transforms of length `len` (at least 1).
    pub fn new(len: usize) -> Fourier {
        let mut planner = FftPlanner::new();
        let forward = planner.plan_fft_forward(len);
        let inverse = planner.plan_fft_inverse(len);
        let scratch_len = forward
            .get_inplace_scratch_len()
            .max(inverse.get_inplace_scratch_len());
        Fourier {
            len,
            forward,
            inverse,
            buf: vec![Complex64::new(0.0, 0.0); len],
            scratch: vec![Complex64::new(0.0, 0.0); scratch_len],
        }
    }

    /// Number of positive frequencies kept: `1..=half()` (no DC, no Nyquist).
    pub fn half(&self) -> usize {
        self.len.saturating_sub(1) / 2
    }

    /// Spectrum bins `1..=half()` of a real signal (zero-padded to `len`).
    pub fn forward_half(&mut self, x: &[f64], out: &mut [Complex64]) {
        for (i, b) in self.buf.iter_mut().enumerate() {
            *b = Complex64::new(x.get(i).copied().unwrap_or(0.0), 0.0);
        }
        self.forward
            .process_with_scratch(&mut self.buf, &mut self.scratch);
        let h = self.half();
        out[..h].copy_from_slice(&self.buf[1..=h]);
    }

    /// The real signal whose bins `1..=spec.len()` are `spec` (others zero), normalised so that
    /// `inverse_half(forward_half(x)) == x` for band-limited zero-mean `x`.
    pub fn inverse_half(&mut self, spec: &[Complex64], out: &mut [f64]) {
        let n = self.len as f64;
        self.inverse_of_half(spec);
        for (o, b) in out.iter_mut().zip(&self.buf) {
            *o = b.re / n;
        }
    }

    /// `c(tau) = sum_f 2 Re(p_f exp(i w_f tau))` for every integer lag `tau in 0..len`.
    pub fn correlate(&mut self, p: &[Complex64], out: &mut [f64]) {
        self.inverse_of_half(p);
        for (o, b) in out.iter_mut().zip(&self.buf) {
            *o = b.re;
        }
    }

    /// The unnormalised inverse transform of the conjugate-symmetric spectrum whose bins
    /// `1..=spec.len()` are `spec` (others zero), into `buf`.
    fn inverse_of_half(&mut self, spec: &[Complex64]) {
        let n = self.len;
        let h = self.half();
        self.buf
            .iter_mut()
            .for_each(|b| *b = Complex64::new(0.0, 0.0));
        for f in 1..=h.min(spec.len()) {
            self.buf[f] = spec[f - 1];
            self.buf[n - f] = spec[f - 1].conj();
        }
        self.inverse
            .process_with_scratch(&mut self.buf, &mut self.scratch);
    }

    /// Plain forward transform of a complex buffer of length `len`, in place.
    pub fn forward_full(&mut self, data: &mut [Complex64]) {
        self.forward.process_with_scratch(data, &mut self.scratch);
    }

    /// Plain inverse transform (unnormalised), in place.
    pub fn inverse_full(&mut self, data: &mut [Complex64]) {
        self.inverse.process_with_scratch(data, &mut self.scratch);
    }
}

/// The smallest length >= `min` whose prime factors are 2, 3 and 5.
pub fn good_fft_len(min: usize) -> usize {
    let mut n = min.max(8);
    loop {
        let mut m = n;
        for p in [2, 3, 5] {
            while m.is_multiple_of(p) {
                m /= p;
            }
        }
        if m == 1 {
            return n;
        }
        n += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn signal(len: usize, harmonics: usize) -> Vec<f64> {
        (0..len)
            .map(|t| {
                (1..=harmonics)
                    .map(|f| {
                        let w = 2.0 * std::f64::consts::PI * f as f64 * t as f64 / len as f64;
                        (w + 0.3 * f as f64).cos() / f as f64
                    })
                    .sum()
            })
            .collect()
    }

    #[test]
    fn half_spectrum_round_trips_a_band_limited_signal() {
        for len in [8, 9, 30, 97] {
            let mut fourier = Fourier::new(len);
            let x = signal(len, fourier.half().min(4));
            let mut spec = vec![Complex64::new(0.0, 0.0); fourier.half()];
            fourier.forward_half(&x, &mut spec);
            let mut back = vec![0.0; len];
            fourier.inverse_half(&spec, &mut back);
            for (a, b) in x.iter().zip(&back) {
                assert!((a - b).abs() < 1e-12, "len {len}: {a} against {b}");
            }
        }
    }

    #[test]
    fn correlate_is_the_sum_over_positive_frequencies_at_every_lag() {
        let len = 20;
        let mut fourier = Fourier::new(len);
        let p: Vec<Complex64> = (0..fourier.half())
            .map(|f| Complex64::new(1.0 / (f + 1) as f64, 0.5 - f as f64 * 0.1))
            .collect();
        let mut out = vec![0.0; len];
        fourier.correlate(&p, &mut out);
        for (tau, got) in out.iter().enumerate() {
            let want: f64 = p
                .iter()
                .enumerate()
                .map(|(i, pf)| {
                    let w = 2.0 * std::f64::consts::PI * (i + 1) as f64 * tau as f64 / len as f64;
                    2.0 * (pf * Complex64::new(w.cos(), w.sin())).re
                })
                .sum();
            assert!(
                (got - want).abs() < 1e-12,
                "lag {tau}: {got} against {want}"
            );
        }
    }

    #[test]
    fn full_transforms_are_inverse_up_to_the_length() {
        let len = 12;
        let mut fourier = Fourier::new(len);
        let x: Vec<Complex64> = (0..len)
            .map(|i| Complex64::new(i as f64, (i * i) as f64 * 0.1))
            .collect();
        let mut y = x.clone();
        fourier.forward_full(&mut y);
        fourier.inverse_full(&mut y);
        for (a, b) in x.iter().zip(&y) {
            assert!((a - b / len as f64).norm() < 1e-12);
        }
    }

    #[test]
    fn good_lengths_have_only_small_prime_factors() {
        assert_eq!(good_fft_len(0), 8);
        assert_eq!(good_fft_len(97), 100);
        assert_eq!(good_fft_len(121), 125);
        for min in 1..500 {
            let n = good_fft_len(min);
            assert!(n >= min);
            let mut m = n;
            for p in [2, 3, 5] {
                while m.is_multiple_of(p) {
                    m /= p;
                }
            }
            assert_eq!(m, 1, "{n}");
        }
        assert_eq!(Fourier::new(1).half(), 0);
    }
}
