//! Real-signal FFT helpers with plans made once per length.

use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// Forward and inverse complex FFTs of one length, and scratch space.
pub(crate) struct Fourier {
    pub len: usize,
    forward: Arc<dyn Fft<f64>>,
    inverse: Arc<dyn Fft<f64>>,
    buf: Vec<Complex64>,
    scratch: Vec<Complex64>,
}

impl Fourier {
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
        (self.len - 1) / 2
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
        for (o, b) in out.iter_mut().zip(&self.buf) {
            *o = b.re / n as f64;
        }
    }

    /// `c(tau) = sum_f 2 Re(p_f exp(i w_f tau))` for every integer lag `tau in 0..len`.
    pub fn correlate(&mut self, p: &[Complex64], out: &mut [f64]) {
        let n = self.len;
        let h = self.half();
        self.buf
            .iter_mut()
            .for_each(|b| *b = Complex64::new(0.0, 0.0));
        for f in 1..=h.min(p.len()) {
            self.buf[f] = p[f - 1];
            self.buf[n - f] = p[f - 1].conj();
        }
        self.inverse
            .process_with_scratch(&mut self.buf, &mut self.scratch);
        for (o, b) in out.iter_mut().zip(&self.buf) {
            *o = b.re;
        }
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
pub(crate) fn good_fft_len(min: usize) -> usize {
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
