//! Extended-exponent ("X-number") arithmetic after Fukushima (2012, J. Geodesy 86:271–285):
//! a value is `f · B^e` with B = 2^960, so normalised Legendre functions of degree 10 000 near the
//! poles (far below 1e-308) stay representable. Used for seeds and single-value evaluation; the
//! transform kernels work in plain `f64` once a value has come back into the normal range.

/// B = 2^960.
pub const BIG: f64 = f64::from_bits(((1023 + 960) as u64) << 52);
/// 1/B = 2^-960.
pub const BIG_INV: f64 = f64::from_bits(((1023 - 960) as u64) << 52);
const BIG_SQRT: f64 = f64::from_bits(((1023 + 480) as u64) << 52);
const BIG_SQRT_INV: f64 = f64::from_bits(((1023 - 480) as u64) << 52);

/// `f · 2^(960 e)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct XNum {
    /// Significand part (|f| in [2^-480, 2^480) unless zero).
    pub f: f64,
    /// Exponent in units of 2^960.
    pub e: i32,
}

impl XNum {
    /// Zero.
    pub const ZERO: XNum = XNum { f: 0.0, e: 0 };

    /// `f` as an X-number (normalised).
    pub fn new(f: f64) -> Self {
        XNum { f, e: 0 }.normalized()
    }

    /// Bring |f| into [2^-480, 2^480) (or zero).
    #[inline]
    pub fn normalized(mut self) -> Self {
        if self.f == 0.0 {
            self.e = 0;
            return self;
        }
        let a = self.f.abs();
        if a >= BIG_SQRT {
            self.f *= BIG_INV;
            self.e += 1;
        } else if a < BIG_SQRT_INV {
            self.f *= BIG;
            self.e -= 1;
        }
        self
    }

    /// self · g (normalised).
    #[inline]
    pub fn mul_f64(self, g: f64) -> Self {
        XNum {
            f: self.f * g,
            e: self.e,
        }
        .normalized()
    }

    /// a·x + b·y, with exponents aligned.
    #[inline]
    pub fn lin2(a: f64, x: XNum, b: f64, y: XNum) -> XNum {
        let d = x.e - y.e;
        let r = if x.f == 0.0 {
            XNum { f: b * y.f, e: y.e }
        } else if y.f == 0.0 {
            XNum { f: a * x.f, e: x.e }
        } else if d == 0 {
            XNum {
                f: a * x.f + b * y.f,
                e: x.e,
            }
        } else if d == 1 {
            XNum {
                f: a * x.f + b * y.f * BIG_INV,
                e: x.e,
            }
        } else if d == -1 {
            XNum {
                f: a * x.f * BIG_INV + b * y.f,
                e: y.e,
            }
        } else if d > 1 {
            XNum { f: a * x.f, e: x.e }
        } else {
            XNum { f: b * y.f, e: y.e }
        };
        r.normalized()
    }

    /// The value as an `f64` (0 if it underflows, ±∞ never happens for Legendre values).
    pub fn to_f64(self) -> f64 {
        match self.e {
            0 => self.f,
            e if e < 0 => {
                let mut v = self.f;
                for _ in 0..(-e) {
                    v *= BIG_INV;
                    if v == 0.0 {
                        break;
                    }
                }
                v
            }
            e => {
                let mut v = self.f;
                for _ in 0..e {
                    v *= BIG;
                }
                v
            }
        }
    }

    /// log10 |value| (−∞ for zero).
    pub fn log10_abs(self) -> f64 {
        self.f.abs().log10() + self.e as f64 * 960.0 * std::f64::consts::LOG10_2
    }

    /// Decimal mantissa and exponent: value = m · 10^k with 1 ≤ |m| < 10.
    pub fn to_decimal(self) -> (f64, i64) {
        if self.f == 0.0 {
            return (0.0, 0);
        }
        let l = self.log10_abs();
        let k = l.floor();
        let m = 10f64.powf(l - k) * self.f.signum();
        (m, k as i64)
    }
}
