//! Where each quantity sits in the learned model's vectors (docs/design.md §5), so that every
//! packer and unpacker outside the model reads one definition. n zones throughout; the
//! two-node zone adds n unmeasured mass temperatures T_m after the zone air temperatures.

use std::ops::Range;

/// What a node state is, for weights and bounds keyed by kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateKind {
    /// A zone air temperature T_z,i (measured).
    Zone,
    /// A zone's thermal-mass temperature T_m,i (two-node zone only, unmeasured).
    Mass,
    /// The cooling-coil supply temperature T_sc (measured).
    CoolingSupply,
    /// A reheat supply temperature T_sh,i (measured).
    ReheatSupply,
}

/// The node state x = [x_c, x_d] = [T_z (n), T_m (n, two-node only), T_sc, T_sh (n)], °C.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct States {
    /// Number of zones n.
    pub n: usize,
    /// Whether each zone has a mass node T_m (the two-node zone).
    pub mass: bool,
}

impl States {
    /// Mass nodes: n for the two-node zone, 0 for the one-node zone.
    fn n_m(&self) -> usize {
        if self.mass {
            self.n
        } else {
            0
        }
    }
    /// Zone air temperatures T_z (the first continuous states).
    pub fn t_z(&self) -> Range<usize> {
        0..self.n
    }
    /// Mass temperatures T_m (empty for the one-node zone).
    pub fn t_m(&self) -> Range<usize> {
        self.n..self.n + self.n_m()
    }
    /// Cooling-coil supply temperature T_sc (the first discrete state).
    pub fn t_sc(&self) -> usize {
        self.n + self.n_m()
    }
    /// Reheat supply temperatures T_sh (the other discrete states).
    pub fn t_sh(&self) -> Range<usize> {
        self.t_sc() + 1..self.len()
    }
    /// Continuous states x_c = [T_z, T_m].
    pub fn continuous(&self) -> Range<usize> {
        0..self.t_sc()
    }
    /// Discrete states x_d = [T_sc, T_sh].
    pub fn discrete(&self) -> Range<usize> {
        self.t_sc()..self.len()
    }
    /// Length of x.
    pub fn len(&self) -> usize {
        2 * self.n + 1 + self.n_m()
    }
    /// Never empty: T_sc is always there.
    pub fn is_empty(&self) -> bool {
        false
    }
    /// What state s is.
    pub fn kind(&self, s: usize) -> StateKind {
        if s < self.n {
            StateKind::Zone
        } else if s < self.t_sc() {
            StateKind::Mass
        } else if s == self.t_sc() {
            StateKind::CoolingSupply
        } else {
            StateKind::ReheatSupply
        }
    }
}

/// The BMS measurement y = [T_z (n), T_sc, T_sh (n)], °C (NaN where a sensor is out): what
/// the MHE fits and the identification scores. The same for both zone forms; the two-node
/// zone's mass temperatures are not measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Measured {
    /// Number of zones n.
    pub n: usize,
    /// The model's state layout, which y is a part of.
    pub states: States,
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
    /// The node state each measured quantity is: y_j = x_{state_of(j)} (the identity for the
    /// one-node zone, which measures its whole state).
    pub fn state_of(&self, j: usize) -> usize {
        if j < self.n {
            j
        } else {
            j - self.n + self.states.t_sc()
        }
    }
    /// The measured part of a state x: y = h(x).
    pub fn of_state(&self, x: &[f64]) -> Vec<f64> {
        (0..self.len()).map(|j| x[self.state_of(j)]).collect()
    }
    /// A state x from a complete measurement y (no NaN): each mass temperature taken from
    /// `mass_c` if given (a previous estimate's), else equal to its zone's air temperature
    /// (the steady state with no gains).
    pub fn state_from(&self, y: &[f64], mass_c: Option<&[f64]>) -> Vec<f64> {
        let mut x = vec![0.0; self.states.len()];
        for (j, &v) in y.iter().enumerate() {
            x[self.state_of(j)] = v;
        }
        for (i, s) in self.states.t_m().enumerate() {
            x[s] = mass_c.map_or(y[i], |m| m[i]);
        }
        x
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

/// The disturbance data d = [T_amb °C, GHI η W/m², Q_occ (n) W, I_facade (n) W/m²], the same
/// for both zone forms: the one-node zone's solar input is GHI, the two-node zone's is each
/// zone's facade irradiance (0 for an interior zone).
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
    /// Irradiance on each zone's facade.
    pub fn facade(&self) -> Range<usize> {
        self.n + 2..2 * self.n + 2
    }
    /// Length of d.
    pub fn len(&self) -> usize {
        2 * self.n + 2
    }
    /// Never empty: T_amb and η are always there.
    pub fn is_empty(&self) -> bool {
        false
    }
    /// d from its parts (n = `q_occ_w.len()`; `facade_w_per_m2` must have as many entries).
    pub fn pack(
        t_amb_c: f64,
        ghi_w_per_m2: f64,
        q_occ_w: &[f64],
        facade_w_per_m2: &[f64],
    ) -> Vec<f64> {
        debug_assert_eq!(q_occ_w.len(), facade_w_per_m2.len());
        let mut d = Vec::with_capacity(2 * q_occ_w.len() + 2);
        d.push(t_amb_c);
        d.push(ghi_w_per_m2);
        d.extend_from_slice(q_occ_w);
        d.extend_from_slice(facade_w_per_m2);
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_tile_their_vectors() {
        let n = 5;
        for mass in [false, true] {
            let s = States { n, mass };
            assert_eq!(s.continuous().len() + s.discrete().len(), s.len());
            assert_eq!(s.discrete().start, s.t_sc());
            assert_eq!(s.t_sh().end, s.len());
            assert_eq!(s.t_m().len(), if mass { n } else { 0 });
            let kinds: Vec<StateKind> = (0..s.len()).map(|i| s.kind(i)).collect();
            assert_eq!(
                kinds.iter().filter(|k| **k == StateKind::Mass).count(),
                s.t_m().len()
            );
            assert_eq!(kinds[s.t_sc()], StateKind::CoolingSupply);
            let m = Measured { n, states: s };
            let y = Measured::pack(&[1.0; 5], 2.0, &[3.0; 5]);
            assert_eq!(y.len(), m.len());
            let (t_z, t_sc, t_sh) = m.split(&y);
            assert_eq!((t_z, t_sc, t_sh), (&[1.0; 5][..], 2.0, &[3.0; 5][..]));
            // h(x) of the state built from y gives y back; mass nodes start at their zone's air.
            let x = m.state_from(&y, None);
            assert_eq!(x.len(), s.len());
            assert_eq!(m.of_state(&x), y);
            assert!(s.t_m().all(|i| x[i] == 1.0));
            assert_eq!(x[s.t_sc()], 2.0);
        }
        let d = Disturbances::pack(30.0, 500.0, &[7.0; 5], &[9.0; 5]);
        let dl = Disturbances { n };
        assert_eq!(d.len(), dl.len());
        assert_eq!(
            (d[Disturbances::T_AMB], d[Disturbances::GHI]),
            (30.0, 500.0)
        );
        assert_eq!(&d[dl.q_occ()], &[7.0; 5]);
        assert_eq!(&d[dl.facade()], &[9.0; 5]);
        assert_eq!(Inputs { n }.t_zs().end, Inputs { n }.len());
    }
}
