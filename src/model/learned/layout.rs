//! Where each quantity sits in the learned model's vectors (docs/design.md §5), so that every
//! packer and unpacker outside the model reads one definition. n zones throughout.

use std::ops::Range;

/// The node state x = [x_c, x_d] = [T_z (n), T_sc, T_sh (n)], °C.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct States {
    /// Number of zones n.
    pub n: usize,
}

impl States {
    /// Zone air temperatures T_z (the continuous states x_c).
    pub fn t_z(&self) -> Range<usize> {
        0..self.n
    }
    /// Cooling-coil supply temperature T_sc (the first discrete state).
    pub fn t_sc(&self) -> usize {
        self.n
    }
    /// Reheat supply temperatures T_sh (the other discrete states).
    pub fn t_sh(&self) -> Range<usize> {
        self.n + 1..2 * self.n + 1
    }
    /// Continuous states x_c.
    pub fn continuous(&self) -> Range<usize> {
        self.t_z()
    }
    /// Discrete states x_d = [T_sc, T_sh].
    pub fn discrete(&self) -> Range<usize> {
        self.n..2 * self.n + 1
    }
    /// Length of x.
    pub fn len(&self) -> usize {
        2 * self.n + 1
    }
    /// Never empty: T_sc is always there.
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// The BMS measurement y = [T_z (n), T_sc, T_sh (n)], °C (NaN where a sensor is out): what
/// the MHE fits and the identification scores.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Measured {
    /// Number of zones n.
    pub n: usize,
}

impl Measured {
    /// Zone air temperatures T_z.
    pub fn t_z(&self) -> Range<usize> {
        0..self.n
    }
    /// Cooling-coil supply temperature T_sc.
    pub fn t_sc(&self) -> usize {
        self.n
    }
    /// Reheat supply temperatures T_sh.
    pub fn t_sh(&self) -> Range<usize> {
        self.n + 1..2 * self.n + 1
    }
    /// Length of y.
    pub fn len(&self) -> usize {
        2 * self.n + 1
    }
    /// Never empty: T_sc is always there.
    pub fn is_empty(&self) -> bool {
        false
    }
    /// y from its parts (n = `t_z_c.len()`; `t_sh_c` must have as many entries).
    pub fn pack(t_z_c: &[f64], t_sc_c: f64, t_sh_c: &[f64]) -> Vec<f64> {
        debug_assert_eq!(t_z_c.len(), t_sh_c.len());
        let mut y = Vec::with_capacity(2 * t_z_c.len() + 1);
        y.extend_from_slice(t_z_c);
        y.push(t_sc_c);
        y.extend_from_slice(t_sh_c);
        y
    }
    /// The parts (T_z, T_sc, T_sh) of a y of this layout.
    pub fn split<'a>(&self, y: &'a [f64]) -> (&'a [f64], f64, &'a [f64]) {
        (&y[self.t_z()], y[self.t_sc()], &y[self.t_sh()])
    }
    /// The node state each measured quantity is (the one-node model measures its whole
    /// state: y_j = x_j).
    pub fn state_of(&self, j: usize) -> usize {
        j
    }
}

/// The inputs u = [T_cs, T_zs (n)], °C (the supervisory setpoints).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Inputs {
    /// Number of zones n.
    pub n: usize,
}

impl Inputs {
    /// Cooling-coil supply setpoint T_cs.
    pub const T_CS: usize = 0;
    /// Zone supply (reheat) setpoints T_zs.
    pub fn t_zs(&self) -> Range<usize> {
        1..self.n + 1
    }
    /// Length of u.
    pub fn len(&self) -> usize {
        self.n + 1
    }
    /// Never empty: T_cs is always there.
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// The disturbance data d = [T_amb °C, GHI η W/m², Q_occ (n) W].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Disturbances {
    /// Number of zones n.
    pub n: usize,
}

impl Disturbances {
    /// Outdoor dry-bulb T_amb.
    pub const T_AMB: usize = 0;
    /// Global horizontal irradiance η.
    pub const GHI: usize = 1;
    /// Internal gains Q_occ.
    pub fn q_occ(&self) -> Range<usize> {
        2..self.n + 2
    }
    /// Length of d.
    pub fn len(&self) -> usize {
        self.n + 2
    }
    /// Never empty: T_amb and η are always there.
    pub fn is_empty(&self) -> bool {
        false
    }
    /// d from its parts (n = `q_occ_w.len()`).
    pub fn pack(t_amb_c: f64, ghi_w_per_m2: f64, q_occ_w: &[f64]) -> Vec<f64> {
        let mut d = Vec::with_capacity(q_occ_w.len() + 2);
        d.push(t_amb_c);
        d.push(ghi_w_per_m2);
        d.extend_from_slice(q_occ_w);
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_tile_their_vectors() {
        let n = 5;
        let s = States { n };
        assert_eq!(s.continuous().len() + s.discrete().len(), s.len());
        assert_eq!(s.discrete().start, s.t_sc());
        assert_eq!(s.t_sh().end, s.len());
        let m = Measured { n };
        let y = Measured::pack(&[1.0; 5], 2.0, &[3.0; 5]);
        assert_eq!(y.len(), m.len());
        let (t_z, t_sc, t_sh) = m.split(&y);
        assert_eq!((t_z, t_sc, t_sh), (&[1.0; 5][..], 2.0, &[3.0; 5][..]));
        let d = Disturbances::pack(30.0, 500.0, &[7.0; 5]);
        let dl = Disturbances { n };
        assert_eq!(d.len(), dl.len());
        assert_eq!(
            (d[Disturbances::T_AMB], d[Disturbances::GHI]),
            (30.0, 500.0)
        );
        assert_eq!(&d[dl.q_occ()], &[7.0; 5]);
        assert_eq!(Inputs { n }.t_zs().end, Inputs { n }.len());
    }
}
