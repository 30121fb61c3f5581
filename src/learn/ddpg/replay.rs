//! The replay buffer: a FIFO of the robot's last `capacity` transitions, kept for its whole
//! lifetime (across episodes), with batches drawn uniformly without replacement.
//!
//! Storage is four preallocated arrays (observations, actions, rewards, next observations) so a
//! batch is gathered by row copies straight into the matrices the networks read.

use rand::{Rng, RngExt};

/// A FIFO replay buffer of transitions `(s, a, r, s')`.
#[derive(Clone, Debug)]
pub struct Replay {
    capacity: usize,
    d_obs: usize,
    n_act: usize,
    s: Vec<f32>,
    a: Vec<f32>,
    r: Vec<f32>,
    s2: Vec<f32>,
    len: usize,
    /// Slot the next transition overwrites: the oldest one once full.
    next: usize,
    /// A permutation of `0..len`. Sampling is a partial Fisher–Yates shuffle of it in place;
    /// any arrangement of the slots gives a uniform sample, so it is never reset.
    perm: Vec<usize>,
}

impl Replay {
    /// An empty buffer of `capacity` transitions with `d_obs` observation values and `n_act`
    /// actions each.
    pub fn new(capacity: usize, d_obs: usize, n_act: usize) -> Replay {
        Replay {
            capacity,
            d_obs,
            n_act,
            s: vec![0.0; capacity * d_obs],
            a: vec![0.0; capacity * n_act],
            r: vec![0.0; capacity],
            s2: vec![0.0; capacity * d_obs],
            len: 0,
            next: 0,
            perm: Vec::with_capacity(capacity),
        }
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when nothing has been pushed yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends a transition, overwriting the oldest when full.
    pub fn push(&mut self, s: &[f32], a: &[f32], r: f32, s2: &[f32]) {
        let (d, n, i) = (self.d_obs, self.n_act, self.next);
        self.s[i * d..(i + 1) * d].copy_from_slice(s);
        self.a[i * n..(i + 1) * n].copy_from_slice(a);
        self.r[i] = r;
        self.s2[i * d..(i + 1) * d].copy_from_slice(s2);
        if self.len < self.capacity {
            self.perm.push(self.len);
            self.len += 1;
        }
        self.next = (i + 1) % self.capacity;
    }

    /// Draws `batch ≤ len` distinct slots uniformly into `idx`.
    pub fn sample<R: Rng + ?Sized>(&mut self, rng: &mut R, batch: usize, idx: &mut Vec<usize>) {
        assert!(
            batch <= self.len,
            "batch {batch} > {} transitions",
            self.len
        );
        idx.clear();
        for i in 0..batch {
            let j = rng.random_range(i..self.len);
            self.perm.swap(i, j);
            idx.push(self.perm[i]);
        }
    }

    /// Copies the observations of slots `idx` into `s` (row after row).
    pub fn gather_s(&self, idx: &[usize], s: &mut [f32]) {
        let d = self.d_obs;
        for (out, &i) in s.chunks_exact_mut(d).zip(idx) {
            out.copy_from_slice(&self.s[i * d..(i + 1) * d]);
        }
    }

    /// Copies whole transitions of slots `idx` into the batch matrices.
    pub fn gather(
        &self,
        idx: &[usize],
        s: &mut [f32],
        a: &mut [f32],
        r: &mut [f32],
        s2: &mut [f32],
    ) {
        let (d, n) = (self.d_obs, self.n_act);
        self.gather_s(idx, s);
        for (k, &i) in idx.iter().enumerate() {
            a[k * n..(k + 1) * n].copy_from_slice(&self.a[i * n..(i + 1) * n]);
            r[k] = self.r[i];
            s2[k * d..(k + 1) * d].copy_from_slice(&self.s2[i * d..(i + 1) * d]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// A transition whose every value encodes its push number `k`.
    fn push_numbered(b: &mut Replay, k: usize) {
        let v = k as f32;
        b.push(&[v, v + 0.5], &[v], v, &[-v, -v - 0.5]);
    }

    fn rewards(b: &Replay) -> Vec<f32> {
        let idx: Vec<usize> = (0..b.len()).collect();
        let mut r = vec![0.0; b.len()];
        let (mut s, mut a, mut s2) = (
            vec![0.0; 2 * b.len()],
            vec![0.0; b.len()],
            vec![0.0; 2 * b.len()],
        );
        b.gather(&idx, &mut s, &mut a, &mut r, &mut s2);
        for (k, &rk) in r.iter().enumerate() {
            assert_eq!(s[2 * k], rk, "a slot keeps its transition together");
            assert_eq!(a[k], rk);
            assert_eq!(s2[2 * k + 1], -rk - 0.5);
        }
        r
    }

    #[test]
    fn keeps_the_most_recent_transitions_first_in_first_out() {
        let mut b = Replay::new(5, 2, 1);
        assert!(b.is_empty());
        for k in 0..3 {
            push_numbered(&mut b, k);
        }
        assert_eq!(b.len(), 3);
        assert_eq!(rewards(&b), vec![0.0, 1.0, 2.0]);
        for k in 3..8 {
            push_numbered(&mut b, k);
        }
        assert_eq!(b.len(), 5);
        let mut r = rewards(&b);
        r.sort_by(f32::total_cmp);
        assert_eq!(r, vec![3.0, 4.0, 5.0, 6.0, 7.0], "0, 1, 2 were the oldest");
        push_numbered(&mut b, 8);
        let mut r = rewards(&b);
        r.sort_by(f32::total_cmp);
        assert_eq!(r, vec![4.0, 5.0, 6.0, 7.0, 8.0]);
    }

    #[test]
    fn batches_are_distinct_and_cover_the_buffer_uniformly() {
        let mut b = Replay::new(50, 2, 1);
        for k in 0..30 {
            push_numbered(&mut b, k);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut idx = Vec::new();
        let mut counts = [0usize; 30];
        for _ in 0..3000 {
            b.sample(&mut rng, 10, &mut idx);
            let mut sorted = idx.clone();
            sorted.sort();
            sorted.dedup();
            assert_eq!(sorted.len(), 10, "drawn without replacement: {idx:?}");
            assert!(idx.iter().all(|&i| i < 30));
            for &i in &idx {
                counts[i] += 1;
            }
        }
        // Each slot is drawn with probability 1/3: 1000 ± ~26 (1 sd) times.
        assert!(
            counts.iter().all(|&c| (850..1150).contains(&c)),
            "{counts:?}"
        );
        // A full-size batch is the whole buffer.
        b.sample(&mut rng, 30, &mut idx);
        idx.sort();
        assert_eq!(idx, (0..30).collect::<Vec<_>>());
    }

    #[test]
    fn the_same_seed_draws_the_same_batches() {
        let mut b1 = Replay::new(20, 2, 1);
        for k in 0..20 {
            push_numbered(&mut b1, k);
        }
        let mut b2 = b1.clone();
        let (mut r1, mut r2) = (ChaCha8Rng::seed_from_u64(8), ChaCha8Rng::seed_from_u64(8));
        let (mut i1, mut i2) = (Vec::new(), Vec::new());
        for _ in 0..10 {
            b1.sample(&mut r1, 7, &mut i1);
            b2.sample(&mut r2, 7, &mut i2);
            assert_eq!(i1, i2);
        }
    }
}
