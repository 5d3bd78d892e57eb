//! The measurement window: the last M + 1 samples (measurements, disturbances) and the M
//! inputs between them, oldest first.

use std::collections::VecDeque;

/// One sample's data.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WindowNode {
    /// Measured states y = [T_z (n), T_sc, T_sh (n)], NaN where missing (saved as `null`,
    /// read back as NaN).
    #[serde(deserialize_with = "crate::nan_as_null::vec")]
    pub y: Vec<f64>,
    /// Disturbances d = [T_amb, GHI, Q_occ (n)].
    pub d: Vec<f64>,
}

/// A sliding window of at most `capacity` nodes and the inputs between consecutive nodes.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Window {
    capacity: usize,
    nodes: VecDeque<WindowNode>,
    /// `inputs[l]` was applied from node l to node l + 1.
    inputs: VecDeque<Vec<f64>>,
    /// Index of the newest sample (the count of samples pushed, minus one).
    newest: Option<usize>,
}

impl Window {
    /// An empty window holding up to `capacity` nodes (M + 1).
    pub fn new(capacity: usize) -> Self {
        Self {
            capacity,
            nodes: VecDeque::with_capacity(capacity + 1),
            inputs: VecDeque::with_capacity(capacity),
            newest: None,
        }
    }

    /// Appends a sample; `u_prev` is the input applied since the previous sample (ignored
    /// for the first). Drops the oldest node when full.
    pub fn push(&mut self, node: WindowNode, u_prev: Option<Vec<f64>>) {
        if let (false, Some(u)) = (self.nodes.is_empty(), u_prev) {
            self.inputs.push_back(u);
        }
        self.nodes.push_back(node);
        if self.nodes.len() > self.capacity {
            self.nodes.pop_front();
            self.inputs.pop_front();
        }
        self.newest = Some(self.newest.map_or(0, |k| k + 1));
    }

    /// Drops the oldest node and the input after it, if any.
    pub fn pop_oldest(&mut self) -> Option<WindowNode> {
        let node = self.nodes.pop_front();
        if node.is_some() {
            self.inputs.pop_front();
        }
        node
    }

    /// Holds at most `capacity` nodes from now on, dropping the oldest beyond it.
    pub fn set_capacity(&mut self, capacity: usize) {
        self.capacity = capacity;
        while self.nodes.len() > capacity {
            self.pop_oldest();
        }
    }

    /// The most nodes the window holds (M + 1).
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Number of nodes held.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True before the first sample.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Intervals between the nodes held (len − 1, or 0).
    pub fn intervals(&self) -> usize {
        self.nodes.len().saturating_sub(1)
    }

    /// Sample index of the newest node.
    pub fn newest(&self) -> Option<usize> {
        self.newest
    }

    /// Sample index of the oldest node.
    pub fn oldest(&self) -> Option<usize> {
        self.newest.map(|k| k + 1 - self.nodes.len())
    }

    /// Node l (0 = oldest).
    pub fn node(&self, l: usize) -> &WindowNode {
        &self.nodes[l]
    }

    /// Input from node l to l + 1.
    pub fn input(&self, l: usize) -> &[f64] {
        &self.inputs[l]
    }
}
