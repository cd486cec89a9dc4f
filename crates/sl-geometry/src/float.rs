//! Floating-point error bookkeeping (pbrt-v4 §6.8).

/// Half an ulp at 1.0: the relative error bound of one f32 rounding.
pub const MACHINE_EPSILON: f32 = f32::EPSILON * 0.5;

/// `γ(n) = nε / (1 − nε)`, the bound on the relative error of `n` rounded
/// operations (pbrt-v4 eq. 6.29).
#[inline]
pub fn gamma(n: i32) -> f32 {
    let ne = n as f32 * MACHINE_EPSILON;
    ne / (1.0 - ne)
}

/// The next representable f32 above `v` (pbrt `NextFloatUp`).
#[inline]
pub fn next_float_up(v: f32) -> f32 {
    // -0.0 steps to the smallest positive subnormal, as in pbrt.
    if v == 0.0 { f32::from_bits(1) } else { v.next_up() }
}

/// The next representable f32 below `v` (pbrt `NextFloatDown`).
#[inline]
pub fn next_float_down(v: f32) -> f32 {
    if v == 0.0 { -f32::from_bits(1) } else { v.next_down() }
}

/// `a·b − c·d` with about one rounding error of the result: the products
/// are exact in f64 (24 + 24 significant bits), their difference is rounded
/// once there and then to f32. Unlike Kahan's f32 algorithm it needs no
/// fused multiply–add (a library call without `-C target-feature=+fma`),
/// and its sign is always exact: zero only when the exact value is zero or
/// underflows f32.
#[inline(always)]
pub(crate) fn difference_of_products(a: f32, b: f32, c: f32, d: f32) -> f32 {
    (a as f64 * b as f64 - c as f64 * d as f64) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gamma_grows_with_n() {
        assert!(gamma(1) > 0.0);
        assert!(gamma(3) > gamma(2));
        assert!((gamma(1) - 5.960_464_5e-8).abs() < 1e-12);
    }

    #[test]
    fn next_float_steps_one_ulp() {
        for v in [1.0f32, -3.5, 1e-30, 1e30, 0.0] {
            assert!(next_float_up(v) > v);
            assert!(next_float_down(v) < v);
        }
    }

    #[test]
    fn difference_of_products_is_exact_on_cancellation() {
        // a·b and c·d agree in all but the last bits: the naive formula loses them.
        let (a, b) = (1.0f32 + f32::EPSILON, 1.0f32 - f32::EPSILON);
        let exact = (a as f64) * (b as f64) - 1.0;
        let got = difference_of_products(a, b, 1.0, 1.0) as f64;
        assert!((got - exact).abs() <= exact.abs() * 1e-6);
    }
}
