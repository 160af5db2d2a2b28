//! The campaign's random source: counter-based, so the numbers of run `i` are a pure function of
//! (seed, i, key) whatever order, job or shard computes them. A stream is keyed by the campaign
//! seed, the run index and a stable hash of the key's name (FNV-1a), and yields SplitMix64
//! outputs (Steele, Lea and Flood 2014) of consecutive counters: adding or removing a key never
//! changes the draws of another.

/// SplitMix64's output function: a bijective 64-bit mixer.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// SplitMix64's increment (the golden ratio in 64 bits).
const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// FNV-1a, 64 bits: a stable hash of a key's name (not `std`'s, which may change).
pub fn key_hash(name: &str) -> u64 {
    let mut h: u64 = 0xCBF2_9CE4_8422_2325;
    for b in name.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01B3);
    }
    h
}

/// The numbers of one key in one run.
#[derive(Debug, Clone)]
pub struct Stream {
    base: u64,
    counter: u64,
}

impl Stream {
    /// The stream of key `key` (its column name) in run `run` of a campaign seeded `seed`.
    pub fn new(seed: u64, run: u64, key: &str) -> Stream {
        let base = mix(mix(mix(seed ^ GAMMA).wrapping_add(run)) ^ key_hash(key));
        Stream { base, counter: 0 }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.counter += 1;
        mix(self.base.wrapping_add(self.counter.wrapping_mul(GAMMA)))
    }

    /// Uniform in the open interval (0, 1): 53 bits, never 0 or 1 (the inverse CDF needs that).
    pub fn open01(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform integer in [lo, hi] (lo <= hi), by rejection (no modulo bias).
    pub fn integer(&mut self, lo: i64, hi: i64) -> i64 {
        let span = (hi as i128 - lo as i128 + 1) as u128;
        if span > u128::from(u64::MAX) {
            return self.next_u64() as i64;
        }
        let span = span as u64;
        let zone = u64::MAX - (u64::MAX % span + 1) % span;
        loop {
            let x = self.next_u64();
            if x <= zone {
                return (lo as i128 + (x % span) as i128) as i64;
            }
        }
    }
}

/// The standard normal CDF, Phi(x) = erfc(-x / sqrt 2) / 2.
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// The standard normal quantile Phi^-1(p), p in (0, 1): Acklam's rational approximation (relative
/// error < 1.2e-9) refined by one Halley step on `erfc`, so it is accurate to a few ulps.
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    const LOW: f64 = 0.024_25;
    let x = if p < LOW {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - LOW {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        let q = (-2.0 * (1.0 - p).ln()).sqrt();
        -(((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    // Halley refinement.
    let e = normal_cdf(x) - p;
    let u = e * (2.0 * std::f64::consts::PI).sqrt() * (0.5 * x * x).exp();
    x - u / (1.0 + 0.5 * x * u)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_depend_on_seed_run_and_key_only() {
        let a: Vec<u64> = {
            let mut s = Stream::new(7, 3, "plant.vehicle.mass_kg");
            (0..4).map(|_| s.next_u64()).collect()
        };
        let mut again = Stream::new(7, 3, "plant.vehicle.mass_kg");
        assert_eq!(a[0], again.next_u64());
        for (seed, run, key) in [
            (8, 3, "plant.vehicle.mass_kg"),
            (7, 4, "plant.vehicle.mass_kg"),
            (7, 3, "plant.vehicle.volume_m3"),
        ] {
            assert_ne!(Stream::new(seed, run, key).next_u64(), a[0]);
        }
        assert!(a.windows(2).all(|w| w[0] != w[1]));
    }

    #[test]
    fn uniform_and_integer_stay_in_range_and_fill_it() {
        let mut s = Stream::new(1, 0, "k");
        let mut seen = [false; 5];
        let mut sum = 0.0;
        for _ in 0..10_000 {
            let u = s.open01();
            assert!(u > 0.0 && u < 1.0);
            sum += u;
            let k = s.integer(-2, 2);
            assert!((-2..=2).contains(&k));
            seen[(k + 2) as usize] = true;
        }
        assert!((sum / 10_000.0 - 0.5).abs() < 0.02, "{}", sum / 10_000.0);
        assert!(seen.iter().all(|s| *s));
        assert_eq!(s.integer(5, 5), 5);
    }

    #[test]
    fn quantile_inverts_the_cdf() {
        for p in [1e-12, 1e-6, 0.001, 0.02425, 0.1, 0.5, 0.8, 0.975, 0.999_999] {
            let x = normal_quantile(p);
            assert!((normal_cdf(x) - p).abs() <= 1e-12 * p.max(1e-3), "{p}: {x}");
        }
        assert!((normal_quantile(0.975) - 1.959_963_984_540_054).abs() < 1e-12);
        assert_eq!(normal_quantile(0.5), 0.0);
    }
}
