//! A counter-based random generator: every number is a pure function of
//! (seed, stream, a, b, c), so results never depend on the order numbers are
//! drawn in, the thread count or the backend (docs/design.md §6). The mixer is
//! SplitMix64's finaliser applied to a Weyl-sequenced key.

/// Mixes 64 bits (SplitMix64 finaliser; a bijection with full avalanche).
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The random 64-bit word at counter (seed, stream, a, b, c).
#[inline]
pub fn word(seed: u64, stream: u64, a: u64, b: u64, c: u64) -> u64 {
    const W: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut h = mix64(seed.wrapping_add(W));
    for v in [stream, a, b, c] {
        h = mix64(h ^ v.wrapping_add(W).wrapping_mul(0xd6e8_feb8_6659_fd93));
    }
    h
}

/// Uniform in [0, 1) with 53 random bits, at counter (seed, stream, a, b, c).
#[inline]
pub fn uniform(seed: u64, stream: u64, a: u64, b: u64, c: u64) -> f64 {
    (word(seed, stream, a, b, c) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A seeded permutation of 0..n (Fisher–Yates driven by the counter generator).
pub fn permutation(seed: u64, stream: u64, n: usize) -> Vec<usize> {
    let mut p: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = (word(seed, stream, i as u64, 0, 0) % (i as u64 + 1)) as usize;
        p.swap(i, j);
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_is_in_range_and_roughly_uniform() {
        let n = 100_000;
        let mut hist = [0usize; 10];
        for i in 0..n {
            let u = uniform(7, 1, i, 2, 3);
            assert!((0.0..1.0).contains(&u));
            hist[(u * 10.0) as usize] += 1;
        }
        for h in hist {
            assert!((h as f64 - 10_000.0).abs() < 500.0, "{hist:?}");
        }
    }

    #[test]
    fn counters_are_independent_keys() {
        assert_ne!(word(1, 0, 0, 0, 1), word(1, 0, 0, 1, 0));
        assert_ne!(word(1, 0, 0, 0, 0), word(2, 0, 0, 0, 0));
        assert_eq!(word(9, 8, 7, 6, 5), word(9, 8, 7, 6, 5));
        let p = permutation(3, 0, 50);
        let mut s = p.clone();
        s.sort();
        assert_eq!(s, (0..50).collect::<Vec<_>>());
        assert_ne!(p, (0..50).collect::<Vec<_>>());
    }
}
