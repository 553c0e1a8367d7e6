//! Double-double arithmetic (hi + lo, ~106-bit significand) for the few places where a
//! double is not enough: Gauss–Legendre weights and reference Legendre columns near the poles.

/// Double-double number hi + lo (|lo| ≤ ulp(hi)/2), for the final Newton step and weights.
#[derive(Clone, Copy, Debug)]
pub struct Dd(pub f64, pub f64);

// Named methods (not operator traits) keep the rounding steps explicit at call sites.
#[allow(clippy::should_implement_trait)]
impl Dd {
    /// a + b exactly as a double-double (Knuth's two-sum).
    #[inline(always)]
    pub fn two_sum(a: f64, b: f64) -> Dd {
        let s = a + b;
        let bb = s - a;
        Dd(s, (a - (s - bb)) + (b - bb))
    }
    /// self + o.
    #[inline(always)]
    pub fn add(self, o: Dd) -> Dd {
        let Dd(s, e) = Dd::two_sum(self.0, o.0);
        let e = e + self.1 + o.1;
        let h = s + e;
        Dd(h, e - (h - s))
    }
    /// −self.
    #[inline(always)]
    pub fn neg(self) -> Dd {
        Dd(-self.0, -self.1)
    }
    /// self · b (b a double; exact product via fused multiply-add).
    #[inline(always)]
    pub fn mul_f(self, b: f64) -> Dd {
        let p = self.0 * b;
        let e = self.0.mul_add(b, -p) + self.1 * b;
        let h = p + e;
        Dd(h, e - (h - p))
    }
    /// self · o.
    #[inline(always)]
    pub fn mul(self, o: Dd) -> Dd {
        let p = self.0 * o.0;
        let e = self.0.mul_add(o.0, -p) + (self.0 * o.1 + self.1 * o.0);
        let h = p + e;
        Dd(h, e - (h - p))
    }
    /// self / b (b a double).
    #[inline(always)]
    pub fn div_f(self, b: f64) -> Dd {
        let q = self.0 / b;
        let r = self.add(Dd(q, 0.0).mul_f(b).neg());
        let q2 = r.0 / b;
        let h = q + q2;
        Dd(h, q2 - (h - q))
    }

    /// √self (one Newton correction on the double square root).
    #[inline(always)]
    pub fn sqrt(self) -> Dd {
        let s = self.0.sqrt();
        let r = self.add(Dd(s, 0.0).mul(Dd(s, 0.0)).neg());
        let c = r.0 / (2.0 * s);
        let h = s + c;
        Dd(h, c - (h - s))
    }

    /// self / o.
    #[inline(always)]
    pub fn div(self, o: Dd) -> Dd {
        let q = self.0 / o.0;
        let r = self.add(o.mul(Dd(q, 0.0)).neg());
        let q2 = r.0 / o.0;
        let h = q + q2;
        Dd(h, q2 - (h - q))
    }
}
