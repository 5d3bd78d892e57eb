//! Deduplicating builder of sparse patterns: each (row, col) gets one value slot.

use std::collections::BTreeMap;

/// Collects structural nonzeros in first-seen order and hands out their value indices.
#[derive(Debug, Default)]
pub(super) struct PatternBuilder {
    index: BTreeMap<(usize, usize), usize>,
    entries: Vec<(usize, usize)>,
}

impl PatternBuilder {
    /// Value index of (row, col), adding it on first use.
    pub(super) fn entry(&mut self, row: usize, col: usize) -> usize {
        let next = self.entries.len();
        let idx = *self.index.entry((row, col)).or_insert(next);
        if idx == next {
            self.entries.push((row, col));
        }
        idx
    }

    /// Value index of the lower-triangle entry (max, min) of a symmetric matrix.
    pub(super) fn lower(&mut self, a: usize, b: usize) -> usize {
        self.entry(a.max(b), a.min(b))
    }

    /// The pattern, in value order.
    pub(super) fn finish(self) -> Vec<(usize, usize)> {
        self.entries
    }
}
