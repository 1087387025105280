//! Walker's alias method: O(1) sampling of a discrete distribution, used for
//! emissive triangles (by power) and environment-map texels (by luminance × sin θ).

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct AliasEntry {
    /// Probability of keeping this bin when it is drawn.
    pub threshold: f32,
    /// The bin taken otherwise.
    pub alias: u32,
    /// Normalized probability of this bin (its pdf), for MIS.
    pub pdf: f32,
    pub _pad: u32,
}

/// An alias table over a discrete distribution.
#[derive(Clone, Debug, Default)]
pub struct AliasTable {
    /// One entry per bin.
    pub entries: Vec<AliasEntry>,
    /// The sum of the weights it was built from.
    pub total: f64,
}

impl AliasTable {
    /// Builds the table; negative or non-finite weights count as zero.
    /// All-zero weights give a uniform table with `total == 0`.
    pub fn new(weights: &[f64]) -> Self {
        let n = weights.len();
        if n == 0 {
            return Self::default();
        }
        let clean: Vec<f64> = weights
            .iter()
            .map(|w| if w.is_finite() && *w > 0.0 { *w } else { 0.0 })
            .collect();
        let total: f64 = clean.iter().sum();
        let probs: Vec<f64> = if total > 0.0 {
            clean.iter().map(|w| w / total).collect()
        } else {
            vec![1.0 / n as f64; n]
        };
        let mut scaled: Vec<f64> = probs.iter().map(|p| p * n as f64).collect();
        let mut entries: Vec<AliasEntry> = probs
            .iter()
            .enumerate()
            .map(|(i, p)| AliasEntry {
                threshold: 1.0,
                alias: i as u32,
                pdf: *p as f32,
                _pad: 0,
            })
            .collect();
        let mut small: Vec<usize> = Vec::new();
        let mut large: Vec<usize> = Vec::new();
        for (i, s) in scaled.iter().enumerate() {
            if *s < 1.0 {
                small.push(i)
            } else {
                large.push(i)
            }
        }
        while let (Some(s), Some(&l)) = (small.pop(), large.last()) {
            entries[s].threshold = scaled[s] as f32;
            entries[s].alias = l as u32;
            scaled[l] -= 1.0 - scaled[s];
            if scaled[l] < 1.0 {
                large.pop();
                small.push(l);
            }
        }
        // Leftovers (rounding) keep themselves.
        Self { entries, total }
    }

    /// CPU-side sampling, for tests: `u` in [0,1).
    pub fn sample(&self, u: f32) -> usize {
        let n = self.entries.len();
        let x = u * n as f32;
        let i = (x as usize).min(n - 1);
        let frac = x - i as f32;
        if frac < self.entries[i].threshold {
            i
        } else {
            self.entries[i].alias as usize
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alias_table_reproduces_distribution() {
        let w = [1.0, 0.0, 3.0, 6.0];
        let t = AliasTable::new(&w);
        let n = 100_000;
        let mut counts = [0usize; 4];
        for k in 0..n {
            counts[t.sample((k as f32 + 0.5) / n as f32)] += 1;
        }
        for (i, c) in counts.iter().enumerate() {
            let expect = w[i] / 10.0;
            assert!((*c as f64 / n as f64 - expect).abs() < 2e-3, "bin {i}: {c}");
        }
        assert_eq!(t.entries[1].pdf, 0.0);
    }
}
