//! Fixed index layouts of the plant's state x, input u and data d (other code relies on
//! them): x = [T_a (n), T_m (n), v_c, I_c, v_h (n), I_h (n)], u = [T_cs, T_zs (n)],
//! d = [T_amb, I_facade (n), Q_occ (n), Q_other (n)].

/// Index arithmetic of the plant vectors for n zones.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlantLayout {
    /// Number of zones n.
    pub n: usize,
}

impl PlantLayout {
    /// Layout for `n` zones.
    pub fn new(n: usize) -> Self {
        Self { n }
    }
    /// Length of x: 4n + 2.
    pub fn n_state(&self) -> usize {
        4 * self.n + 2
    }
    /// Length of u: n + 1.
    pub fn n_input(&self) -> usize {
        self.n + 1
    }
    /// Length of d: 3n + 1.
    pub fn n_data(&self) -> usize {
        3 * self.n + 1
    }
    /// x index of the air temperature T_a,i.
    pub fn t_a(&self, i: usize) -> usize {
        i
    }
    /// x index of the mass temperature T_m,i.
    pub fn t_m(&self, i: usize) -> usize {
        self.n + i
    }
    /// x index of the cooling valve v_c.
    pub fn v_c(&self) -> usize {
        2 * self.n
    }
    /// x index of the cooling integrator I_c.
    pub fn i_c(&self) -> usize {
        2 * self.n + 1
    }
    /// x index of the reheat valve v_h,i.
    pub fn v_h(&self, i: usize) -> usize {
        2 * self.n + 2 + i
    }
    /// x index of the reheat integrator I_h,i.
    pub fn i_h(&self, i: usize) -> usize {
        3 * self.n + 2 + i
    }
    /// u index of T_cs.
    pub fn t_cs(&self) -> usize {
        0
    }
    /// u index of T_zs,i.
    pub fn t_zs(&self, i: usize) -> usize {
        1 + i
    }
    /// d index of T_amb.
    pub fn t_amb(&self) -> usize {
        0
    }
    /// d index of I_facade,i.
    pub fn i_facade(&self, i: usize) -> usize {
        1 + i
    }
    /// d index of Q_occ,i.
    pub fn q_occ(&self, i: usize) -> usize {
        1 + self.n + i
    }
    /// d index of Q_other,i.
    pub fn q_other(&self, i: usize) -> usize {
        1 + 2 * self.n + i
    }
}
