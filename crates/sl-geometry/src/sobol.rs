//! Owen-scrambled Sobol points, padded as pbrt-v4's `PaddedSobolSampler`
//! pads them: every 1-D or 2-D draw takes Sobol's first one or two
//! dimensions at the pixel's sample index permuted by a hash of its own
//! dimension (Kensler's hashed permutation), and scrambles the values by
//! another (Burley 2020's hash-based Owen scrambling). Each draw is then
//! a (0,2)-sequence over the samples of a pixel (its 2^m samples fill
//! every elementary interval of area 2^-m exactly once), and draws of
//! different dimensions are paired by independent random permutations.
//! No direction-number table is needed, so the number of dimensions has
//! no limit of its own.
//!
//! Why a permutation and not Burley's Owen-scrambled index: that shuffle
//! is a nested permutation, and two of them pair a pixel's samples of two
//! dimensions far from randomly — a χ² of the pair's 4 × 4 histogram over
//! 256 samples went past 30 in 4 % of pixels (a random pairing: never),
//! and the glass ball's caustic fireflies doubled its relMSE.

/// Generator-matrix columns of Sobol's second dimension (primitive
/// polynomial x + 1, m₁ = 1): v₀ = ½ and vₖ = vₖ₋₁ ⊕ vₖ₋₁/2, the Pascal
/// triangle mod 2. The first dimension is the van der Corput sequence.
const SOBOL_1: [u32; 32] = {
    let mut v = [0u32; 32];
    v[0] = 1 << 31;
    let mut k = 1;
    while k < 32 {
        v[k] = v[k - 1] ^ (v[k - 1] >> 1);
        k += 1;
    }
    v
};

/// Sobol's first dimension at `index`, as a 0.32 fixed-point fraction.
#[inline]
fn sobol_0(index: u32) -> u32 {
    index.reverse_bits()
}

/// The product of Sobol's second generator matrix with every byte value
/// at each of the index's four bytes: a shuffled index has random high
/// bits, and a bit-by-bit product took a quarter of a path's time.
const SOBOL_1_BYTES: [[u32; 256]; 4] = {
    let mut t = [[0u32; 256]; 4];
    let mut byte = 0;
    while byte < 4 {
        let mut value = 0;
        while value < 256 {
            let mut x = 0u32;
            let mut bit = 0;
            while bit < 8 {
                if value & (1 << bit) != 0 {
                    x ^= SOBOL_1[byte * 8 + bit];
                }
                bit += 1;
            }
            t[byte][value] = x;
            value += 1;
        }
        byte += 1;
    }
    t
};

/// Sobol's second dimension at `index`, as a 0.32 fixed-point fraction.
#[inline]
fn sobol_1(index: u32) -> u32 {
    let [b0, b1, b2, b3] = index.to_le_bytes();
    SOBOL_1_BYTES[0][b0 as usize]
        ^ SOBOL_1_BYTES[1][b1 as usize]
        ^ SOBOL_1_BYTES[2][b2 as usize]
        ^ SOBOL_1_BYTES[3][b3 as usize]
}

/// A nested uniform (Owen) scramble of the 0.32 fraction `x` keyed by
/// `seed`: Burley's hash on the bit-reversed value, so every bit is flipped
/// by a hash of the bits above it only and each dyadic interval maps onto
/// one of the same size: a net stays a net.
#[inline]
fn owen_scramble(x: u32, seed: u32) -> u32 {
    let mut v = x.reverse_bits();
    v = v.wrapping_add(seed);
    // Products with even constants: bit k depends on bits below k only.
    v ^= v.wrapping_mul(0x6c50_b47c);
    v ^= v.wrapping_mul(0xb82f_1e52);
    v ^= v.wrapping_mul(0xc7af_e638);
    v ^= v.wrapping_mul(0x8d22_f6e6);
    v.reverse_bits()
}

/// Element `index` (< `n`) of the random permutation of `0..n` that `seed`
/// picks (Kensler 2013, "Correlated Multi-Jittered Sampling"): a hashed
/// bijection on the smallest power-of-two range holding `n`, each step
/// invertible on the low bits (xor, odd product, xor-shift of the masked
/// value), walked again until it lands below `n`.
fn permutation_element(index: u32, n: u32, seed: u32) -> u32 {
    if n <= 1 {
        return 0;
    }
    let w = u32::MAX >> (n - 1).leading_zeros();
    let mut i = index;
    loop {
        i ^= seed;
        i = i.wrapping_mul(0xe170_893d);
        i ^= seed >> 16;
        i ^= (i & w) >> 4;
        i ^= seed >> 8;
        i = i.wrapping_mul(0x0929_eb3f);
        i ^= seed >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | seed >> 27);
        i = i.wrapping_mul(0x6935_fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dc_b303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e50_1cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860_a3df);
        i &= w;
        i ^= i >> 5;
        if i < n {
            return ((u64::from(i) + u64::from(seed)) % u64::from(n)) as u32;
        }
    }
}

/// Which Sobol point a draw reads: element `local` of the block of `count`
/// indices from `base` (a pixel's samples of one pass, or their
/// sub-samples), permuted per dimension. With `base` a multiple of
/// `count`, a power of two, the block is an aligned one and so a net.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct SampleIndex {
    /// The block's first index.
    pub base: u32,
    /// The draw's place in the block.
    pub local: u32,
    /// The block's size.
    pub count: u32,
}

impl SampleIndex {
    /// The Sobol index for the permutation `seed` picks.
    #[inline]
    fn permuted(self, seed: u32) -> u32 {
        let local = if self.local < self.count {
            self.local
        } else {
            self.local % self.count.max(1)
        };
        self.base.wrapping_add(permutation_element(local, self.count, seed))
    }
}

/// The three 32-bit seeds of one draw: the index permutation and the
/// two values' scrambles.
#[inline]
fn seeds(hash: u64) -> [u32; 3] {
    let h2 = crate::sampling::splitmix64(hash);
    [hash as u32, (hash >> 32) as u32, h2 as u32]
}

/// The 1-D draw of sample `index` whose dimension hashes to `hash`, as a
/// 0.32 fraction.
#[inline]
pub(crate) fn sample_1d(index: SampleIndex, hash: u64) -> u32 {
    let [shuffle, sx, _] = seeds(hash);
    owen_scramble(sobol_0(index.permuted(shuffle)), sx)
}

/// The 2-D draw of sample `index` whose dimension pair hashes to `hash`,
/// as 0.32 fractions.
#[inline]
pub(crate) fn sample_2d(index: SampleIndex, hash: u64) -> [u32; 2] {
    let [shuffle, sx, sy] = seeds(hash);
    let i = index.permuted(shuffle);
    [owen_scramble(sobol_0(i), sx), owen_scramble(sobol_1(i), sy)]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Counts the points of each elementary interval of area 2^-m with
    /// 2^a × 2^(m−a) cells, for every a in 0..=m: a (0,m,2)-net has one in each.
    fn is_net(points: &[[u32; 2]], m: u32) -> bool {
        (0..=m).all(|a| {
            let mut seen = vec![false; 1 << m];
            points.iter().all(|p| {
                let (cx, cy) = (
                    p[0].checked_shr(32 - a).unwrap_or(0),
                    p[1].checked_shr(32 - (m - a)).unwrap_or(0),
                );
                let cell = ((cx << (m - a)) | cy) as usize;
                !std::mem::replace(&mut seen[cell], true)
            })
        })
    }

    #[test]
    fn unscrambled_sobol_is_a_0_2_sequence() {
        // Every aligned block of 2^m points is a net, for each m.
        for m in 0..=10u32 {
            for block in 0..4u32 {
                let pts: Vec<[u32; 2]> = (0..1u32 << m)
                    .map(|i| (block << m) + i)
                    .map(|i| [sobol_0(i), sobol_1(i)])
                    .collect();
                assert!(is_net(&pts, m), "m = {m}, block {block}");
            }
        }
        assert_eq!((1..4).map(sobol_1).collect::<Vec<_>>(), [1 << 31, 3 << 30, 1 << 30]);
    }

    #[test]
    fn the_byte_tables_are_the_generator_matrix() {
        let bitwise = |i: u32| (0..32).filter(|k| i >> k & 1 != 0).fold(0, |x, k| x ^ SOBOL_1[k]);
        for i in (0..4096u32).chain([u32::MAX, 0x8000_0001, 0x1234_5678]) {
            assert_eq!(sobol_1(i), bitwise(i), "{i:#x}");
        }
    }

    #[test]
    fn owen_scrambling_maps_dyadic_intervals_onto_dyadic_intervals() {
        for seed in [0u32, 1, 0xdead_beef, 0x1234_5678] {
            for m in 1..=8u32 {
                // The values of a dyadic interval of size 2^-m all
                // scramble to one interval of that size (their top m bits agree).
                let top = |x: u32| x >> (32 - m);
                let lows: Vec<u32> = (0..64u32).map(|i| owen_scramble((5 << (32 - m)) | i, seed)).collect();
                assert!(lows.iter().all(|&x| top(x) == top(lows[0])));
                // And it permutes the intervals.
                let mut tops: Vec<u32> = (0..1u32 << m)
                    .map(|c| top(owen_scramble(c << (32 - m), seed)))
                    .collect();
                tops.sort_unstable();
                assert!(tops.iter().enumerate().all(|(i, &t)| t == i as u32));
            }
        }
    }

    #[test]
    fn permutations_are_bijections() {
        for n in [1u32, 2, 3, 7, 16, 48, 100, 256, 1000] {
            for seed in [0u32, 1, 0xdead_beef, u32::MAX] {
                let mut seen = vec![false; n as usize];
                for i in 0..n {
                    let p = permutation_element(i, n, seed);
                    assert!(
                        p < n && !std::mem::replace(&mut seen[p as usize], true),
                        "n {n} seed {seed}"
                    );
                }
            }
        }
        let order = |seed| (0..16).map(|i| permutation_element(i, 16, seed)).collect::<Vec<_>>();
        assert_ne!(order(1), order(2));
    }

    #[test]
    fn a_block_of_scrambled_permuted_points_is_a_net() {
        for hash in [1u64, 0x0123_4567_89ab_cdef, u64::MAX] {
            for m in 0..=10u32 {
                for pass in [0u32, 3] {
                    let count = 1 << m;
                    let pts: Vec<[u32; 2]> = (0..count)
                        .map(|local| {
                            sample_2d(
                                SampleIndex {
                                    base: pass * count,
                                    local,
                                    count,
                                },
                                hash,
                            )
                        })
                        .collect();
                    assert!(is_net(&pts, m), "m = {m}, pass {pass}");
                }
            }
        }
    }
}
