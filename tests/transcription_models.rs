//! The generic transcription on the two real models: the learned RC-plus-MLP model and the
//! ground-truth plant model. Forward consistency (collocation = simulation), derivative
//! checks of the whole NLPs, and the size of the office5 MPC transcription.

use lbmpc::building::Building;
use lbmpc::model::{LearnedModel, LearnedModelSpec, MapForm, SupplyHold, ZoneForm};
use lbmpc::nlp::{
    check_derivatives, ipopt_derivative_test, solve, FdSettings, IpoptDerivativeTest, IpoptOptions,
    Nlp, StartPoint,
};
use lbmpc::plant::{PlantDisturbance, PlantModel, PlantParams, Simulator, SimulatorConfig};
use lbmpc::transcription::{CollocationNlp, Freedom, OcpBuilder, OcpSpec};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn spec(intervals: usize, degree: usize, free: Freedom, noise: bool) -> OcpSpec {
    OcpSpec {
        intervals,
        dt_s: 300.0,
        degree,
        elements_per_sample: 1,
        initial_state: free,
        inputs: Freedom::Fixed,
        parameters: free,
        process_noise: noise,
        merged_nodes: false,
    }
}

/// A square problem: everything fixed but the trajectory, no objective.
fn simulate_by_collocation(nlp: &mut CollocationNlp) -> Vec<f64> {
    let sol = solve(
        nlp,
        &IpoptOptions::new().tol(1e-12).constr_viol_tol(1e-12),
        &StartPoint::Cold,
        Default::default(),
    )
    .expect("solve runs");
    assert!(sol.status.is_success(), "{:?}", sol.status);
    sol.x
}

fn plant_disturbance(n: usize) -> PlantDisturbance {
    PlantDisturbance {
        t_amb_c: 30.0,
        i_facade_w_per_m2: (0..n)
            .map(|i| if i < 4 { 150.0 + 50.0 * i as f64 } else { 0.0 })
            .collect(),
        q_occ_w: vec![4000.0, 2500.0, 4000.0, 2500.0, 20000.0],
    }
}

/// A plant state from an hour of operation with the given input, so valves are open.
fn operating_plant(u: &[f64]) -> Simulator {
    let b = Building::office5();
    let params = PlantParams::from_building(&b).expect("office5 is valid");
    let cfg = SimulatorConfig {
        noise_std_k: 0.0,
        q_other_std_w_per_m2: 0.0,
        ..SimulatorConfig::default()
    };
    let x0 = params.initial_state(24.0);
    let mut sim = Simulator::new(params, cfg, x0, 0.0).expect("valid simulator");
    let d = plant_disturbance(5);
    for _ in 0..12 {
        sim.advance(u, &|_t: f64| d.clone()).expect("advance");
    }
    sim
}

/// Worst zone-temperature difference between the collocated plant and the RK4 simulator
/// over 12 samples with setpoint steps, for a degree and elements per sample.
fn plant_collocation_error(degree: usize, elements: usize, rk4_step_s: f64) -> f64 {
    let b = Building::office5();
    let params = PlantParams::from_building(&b).unwrap();
    let model = PlantModel::new(params.clone());
    let mut sim = operating_plant(&[13.0, 23.0, 12.0, 23.5, 12.0, 22.5]);
    let x0 = sim.state().to_vec();
    let d = plant_disturbance(5);
    let k_n = 12;
    let mut s = spec(k_n, degree, Freedom::Fixed, false);
    s.elements_per_sample = elements;
    let mut nlp = OcpBuilder::new(&model, s).unwrap().build();
    let mut dvec = vec![d.t_amb_c];
    dvec.extend(&d.i_facade_w_per_m2);
    dvec.extend(&d.q_occ_w);
    dvec.extend([0.0; 5]);
    for k in 0..=k_n {
        nlp.set_disturbance(k, &dvec);
    }
    for (s, &v) in nlp.layout().xc_node(0).to_vec().iter().zip(&x0) {
        nlp.set_value(*s, v);
    }
    // Setpoint steps at samples 0 and 6 excite the fast valve and PI dynamics and drive
    // valves into and out of saturation.
    let u_at = |k: usize| -> Vec<f64> {
        if k < 6 {
            vec![15.0, 25.0, 12.0, 24.5, 12.0, 22.5]
        } else {
            vec![12.0, 12.0, 23.0, 12.0, 24.0, 25.0]
        }
    };
    for k in 0..k_n {
        for (s, &v) in nlp.layout().input(k).to_vec().iter().zip(&u_at(k)) {
            nlp.set_value(*s, v);
        }
    }
    nlp.set_guess_from_nodes(&vec![x0.clone(); k_n + 1], &vec![vec![]; k_n + 1]);
    let x = simulate_by_collocation(&mut nlp);
    // The reference: the simulator's RK4 at a step fine enough to be exact here.
    sim.set_rk4_step_s(rk4_step_s).unwrap();
    let mut worst: f64 = 0.0;
    for k in 1..=k_n {
        sim.advance(&u_at(k - 1), &|_t: f64| d.clone()).unwrap();
        let coll = nlp.values(nlp.layout().xc_node(k), &x);
        for (c, s) in coll.iter().zip(sim.state()).take(5) {
            worst = worst.max((c - s).abs());
        }
    }
    worst
}

#[test]
fn plant_collocation_reproduces_the_rk4_simulator() {
    for (d, s) in [(4, 1), (4, 2), (3, 5), (4, 5)] {
        for h in [15.0, 1.0] {
            let e = plant_collocation_error(d, s, h);
            println!("plant: degree {d}, {s} element(s)/sample vs RK4 at {h} s: {e:.2e} K");
        }
    }
    // The closed coil loop has a pole near 16 s (valve lag 60 s over a loop gain of about
    // 3.7): one degree-4 polynomial per 300 s sample is accurate to about 2e-2 K through
    // setpoint steps, and 30 s elements reproduce the trajectory to 1e-5 K. The simulator's
    // own 15 s RK4 is off by about 1.4e-4 K here, so the reference is RK4 at 1 s.
    let fine = plant_collocation_error(4, 10, 1.0);
    assert!(fine < 1e-4, "worst zone temperature difference {fine} K");
    let coarse = plant_collocation_error(4, 1, 1.0);
    let mid = plant_collocation_error(4, 3, 1.0);
    assert!(
        coarse < 0.05 && mid < coarse / 10.0 && fine < mid / 10.0,
        "{coarse} {mid} {fine}"
    );
}

fn office5_learned(form: MapForm, hold: SupplyHold) -> LearnedModel {
    office5_learned_with(form, hold, ZoneForm::OneNode)
}

fn office5_learned_with(form: MapForm, hold: SupplyHold, zone: ZoneForm) -> LearnedModel {
    let mut s = LearnedModelSpec::from_building_with(&Building::office5(), form, zone);
    s.hold = hold;
    LearnedModel::new(s).unwrap()
}

/// Realistic learned-model disturbances [T_amb, GHI, Q_occ (5), I_facade (5)] for node k.
fn learned_disturbance(k: usize) -> Vec<f64> {
    let t = k as f64 / 12.0;
    let sun = 250.0 + 200.0 * (t * 0.3).cos();
    vec![
        28.0 + 2.0 * (t * 0.5).sin(),
        400.0 + 300.0 * (t * 0.3).cos(),
        4000.0,
        2500.0,
        4000.0,
        2500.0,
        18000.0 + 2000.0 * t.sin(),
        sun,
        0.8 * sun,
        1.2 * sun,
        0.9 * sun,
        0.0,
    ]
}

/// Parameters that behave like a building: random per §7 but with networks scaled down.
fn plausible_params(model: &LearnedModel, seed: u64) -> Vec<f64> {
    let mut p = model.random_params(seed);
    let rc = model.layout().n_rc();
    for v in &mut p[rc..] {
        *v *= 0.5;
    }
    p
}

#[test]
fn learned_collocation_reproduces_its_forward_simulation() {
    for (hold, zone) in [
        (SupplyHold::FirstOrder, ZoneForm::OneNode),
        (SupplyHold::ZeroOrder, ZoneForm::OneNode),
        (SupplyHold::FirstOrder, ZoneForm::TwoNode),
    ] {
        let model = office5_learned_with(MapForm::Bounded, hold, zone);
        let p = plausible_params(&model, 7);
        let k_n = 12;
        let inputs: Vec<Vec<f64>> = (0..k_n)
            .map(|k| {
                let mut u = vec![13.0 + 0.3 * k as f64];
                u.extend([22.0, 12.0, 23.0, 12.0, 21.0]);
                u
            })
            .collect();
        let dist: Vec<Vec<f64>> = (0..=k_n).map(learned_disturbance).collect();
        let mut xc0 = vec![23.0, 23.5, 24.0, 23.2, 22.8];
        if zone == ZoneForm::TwoNode {
            xc0.extend([24.0, 24.5, 25.0, 24.2, 23.8]);
        }
        let xd0 = vec![14.0, 20.0, 14.0, 22.0, 14.0, 19.0];
        let reference = model
            .simulate(&p, &xc0, &xd0, &inputs, &dist, 300.0, 200)
            .unwrap();
        let mut nlp = OcpBuilder::new(&model, spec(k_n, 4, Freedom::Fixed, false))
            .unwrap()
            .build();
        for (k, d) in dist.iter().enumerate() {
            nlp.set_disturbance(k, d);
        }
        for (s, &v) in nlp.layout().xc_node(0).to_vec().iter().zip(&xc0) {
            nlp.set_value(*s, v);
        }
        for (s, &v) in nlp.layout().xd_node(0).to_vec().iter().zip(&xd0) {
            nlp.set_value(*s, v);
        }
        for (s, &v) in nlp.layout().params().to_vec().iter().zip(&p) {
            nlp.set_value(*s, v);
        }
        for (k, u) in inputs.iter().enumerate() {
            for (s, &v) in nlp.layout().input(k).to_vec().iter().zip(u) {
                nlp.set_value(*s, v);
            }
        }
        nlp.set_guess_from_nodes(&vec![xc0.clone(); k_n + 1], &vec![xd0.clone(); k_n + 1]);
        let x = simulate_by_collocation(&mut nlp);
        let mut worst: f64 = 0.0;
        for k in 1..=k_n {
            let zc = nlp.values(nlp.layout().xc_node(k), &x);
            let zd = nlp.values(nlp.layout().xd_node(k), &x);
            for (a, b) in zc
                .iter()
                .zip(&reference.xc[k])
                .chain(zd.iter().zip(&reference.xd[k]))
            {
                worst = worst.max((a - b).abs());
            }
        }
        println!("learned {hold:?} {zone}: worst difference collocation vs RK4 = {worst:.2e} K");
        assert!(
            worst < 1e-4,
            "{hold:?} {zone}: worst state difference {worst} K"
        );
    }
}

/// An MHE-shaped learned-model NLP: everything free, measurement-like quadratic terms.
fn learned_free_nlp(model: &LearnedModel, k_n: usize, seed: u64) -> (CollocationNlp, Vec<f64>) {
    let mut b = OcpBuilder::new(model, spec(k_n, 4, Freedom::Free, true)).unwrap();
    for k in 0..=k_n {
        for s in b
            .layout()
            .xc_node(k)
            .to_vec()
            .into_iter()
            .chain(b.layout().xd_node(k).to_vec())
        {
            b.add_objective_quadratic(&[(s, 1.0)], -20.0, 25.0);
        }
        let e = b.add_outputs(k);
        b.route_to_objective(e, 0, 0.1);
    }
    let mut nlp = b.build();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let p = plausible_params(model, seed);
    for k in 0..=k_n {
        nlp.set_disturbance(k, &learned_disturbance(k));
    }
    for k in 0..k_n {
        for s in nlp.layout().input(k).to_vec() {
            nlp.set_value(s, rng.random_range(12.0..24.0));
        }
    }
    let x: Vec<f64> = (0..nlp.n_vars())
        .map(|_| rng.random_range(12.0..30.0))
        .collect();
    let mut x = x;
    for (s, &v) in nlp.layout().params().to_vec().iter().zip(&p) {
        if let lbmpc::transcription::Src::Var(i) = s {
            x[*i] = v;
        }
    }
    for k in 0..k_n {
        for &w in nlp.layout().discrete_noise(k) {
            x[w] = rng.random_range(-0.5..0.5);
        }
    }
    (nlp, x)
}

#[test]
fn learned_nlp_with_free_parameters_passes_derivative_checks() {
    for (form, zone) in [
        (MapForm::Paper, ZoneForm::OneNode),
        (MapForm::ZoneAware, ZoneForm::OneNode),
        (MapForm::Bounded, ZoneForm::OneNode),
        (MapForm::Bounded, ZoneForm::TwoNode),
    ] {
        let model = office5_learned_with(form, SupplyHold::FirstOrder, zone);
        let (mut nlp, x) = learned_free_nlp(&model, 6, 11);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let lambda: Vec<f64> = (0..nlp.n_rows())
            .map(|_| rng.random_range(-3.0..3.0))
            .collect();
        let r = check_derivatives(&mut nlp, &x, 1.0, &lambda, &FdSettings::default()).unwrap();
        assert!(r.ok(1e-6, 1e-4), "{form:?} {zone}:\n{r}");
    }
    // Ipopt's own checker on a small window (it is slow beyond a few hundred variables).
    let model = office5_learned(MapForm::Bounded, SupplyHold::FirstOrder);
    let (mut nlp, x) = learned_free_nlp(&model, 1, 12);
    let report = ipopt_derivative_test(
        &mut nlp,
        &x,
        &IpoptOptions::new(),
        &IpoptDerivativeTest::default(),
    )
    .unwrap();
    assert_eq!(report.errors, 0, "{:#?}", report.flagged);
}

#[test]
fn plant_nlp_passes_derivative_checks() {
    let b = Building::office5();
    let model = PlantModel::new(PlantParams::from_building(&b).unwrap());
    let k_n = 3;
    let mut spec = spec(k_n, 4, Freedom::Free, false);
    spec.inputs = Freedom::Free;
    let mut bld = OcpBuilder::new(&model, spec).unwrap();
    for k in 1..=k_n {
        let e = bld.add_outputs(k);
        for o in 0..9 {
            bld.route_to_objective(e, o, 0.01 * (o + 1) as f64);
        }
    }
    let mut nlp = bld.build();
    let d = plant_disturbance(5);
    let mut dvec = vec![d.t_amb_c];
    dvec.extend(&d.i_facade_w_per_m2);
    dvec.extend(&d.q_occ_w);
    dvec.extend([100.0; 5]);
    for k in 0..=k_n {
        nlp.set_disturbance(k, &dvec);
    }
    // A point near operation: states from a running plant, valves and integrators in and
    // out of saturation.
    let sim = operating_plant(&[13.0, 23.0, 12.0, 23.5, 12.0, 22.5]);
    let xs = sim.state().to_vec();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut x = vec![0.0; nlp.n_vars()];
    for k in 0..=k_n {
        for (i, s) in nlp.layout().xc_node(k).to_vec().into_iter().enumerate() {
            if let lbmpc::transcription::Src::Var(v) = s {
                x[v] = xs[i] + rng.random_range(-0.3..0.3);
            }
        }
    }
    for k in 0..k_n {
        for (i, s) in nlp.layout().input(k).to_vec().into_iter().enumerate() {
            if let lbmpc::transcription::Src::Var(v) = s {
                x[v] = [13.0, 23.0, 12.0, 23.5, 12.0, 22.5][i] + rng.random_range(-1.0..1.0);
            }
        }
    }
    // Collocation points: near the node values.
    let x0 = x.clone();
    nlp.set_initial_point(&x0);
    let nodes: Vec<Vec<f64>> = (0..=k_n)
        .map(|k| nlp.values(nlp.layout().xc_node(k), &x0))
        .collect();
    nlp.set_guess_from_nodes(&nodes, &vec![vec![]; k_n + 1]);
    let x = nlp.initial_point();
    let lambda: Vec<f64> = (0..nlp.n_rows())
        .map(|_| rng.random_range(-3.0..3.0))
        .collect();
    let r = check_derivatives(&mut nlp, &x, 1.0, &lambda, &FdSettings::default()).unwrap();
    assert!(r.ok(1e-6, 1e-4), "{r}");
    let small = {
        let mut s2 = spec;
        s2.intervals = 1;
        s2.degree = 2;
        let mut bb = OcpBuilder::new(&model, s2).unwrap();
        let e = bb.add_outputs(1);
        bb.route_to_objective(e, 7, 1e-3);
        let mut n2 = bb.build();
        n2.set_disturbance(0, &dvec);
        n2.set_disturbance(1, &dvec);
        let nodes = vec![xs.clone(); 2];
        n2.set_guess_from_nodes(&nodes, &[vec![], vec![]]);
        for s in n2.layout().input(0).to_vec() {
            n2.set_value(s, 15.0);
        }
        n2
    };
    let mut small = small;
    let xs0 = small.initial_point();
    let report = ipopt_derivative_test(
        &mut small,
        &xs0,
        &IpoptOptions::new(),
        &IpoptDerivativeTest::default(),
    )
    .unwrap();
    assert_eq!(report.errors, 0, "{:#?}", report.flagged);
}

#[test]
fn office5_mpc_transcription_sizes_follow_the_layout() {
    use lbmpc::mpc::{MpcProblem, MpcSettings, NodeStates};
    let (n, n_h, d) = (5, 48, 4);
    let model = office5_learned(MapForm::Bounded, SupplyHold::FirstOrder);
    let separate = MpcSettings {
        node_states: NodeStates::Separate,
        ..MpcSettings::default()
    };
    let p = MpcProblem::new(&model, &separate).unwrap();
    let (rows, cols, jnnz) = p.nlp.jacobian_shape();
    let (_, hnnz) = p.nlp.hessian_shape();
    println!("learned MPC N={n_h} d={d}: {cols} variables, {rows} rows, {jnnz} Jacobian nnz, {hnnz} Hessian nnz");
    // Nodes 1..N (node 0 is data), collocation points, inputs, two slacks per zone and node.
    assert_eq!(
        cols,
        n_h * (n + n + 1) + n_h * d * n + n_h * (n + 1) + n_h * 2 * n
    );
    // Collocation, continuity, discrete maps; per node: comfort (2n) and T_mix. T_sc and
    // T_sh,i are states of the learned model, so their limits are bounds, and the bounded
    // form keeps T_sc ≤ T_sh,i by construction (no rows).
    assert_eq!(
        rows,
        n_h * d * n + n_h * n + n_h * (n + 1) + n_h * (2 * n + 1)
    );
    // The zone-aware form has no such guarantee: T_sc ≤ T_sh,i stays, n rows per node.
    let zone_aware = office5_learned(MapForm::ZoneAware, SupplyHold::FirstOrder);
    let q = MpcProblem::new(&zone_aware, &separate).unwrap();
    assert_eq!(q.nlp.jacobian_shape().0, rows + n_h * n);
    // Merged nodes: the zones' node states are the last collocation points (n per node
    // fewer variables) and the continuity rows go (n per node).
    let merged = MpcSettings {
        node_states: NodeStates::Merged,
        ..MpcSettings::default()
    };
    let m = MpcProblem::new(&model, &merged).unwrap();
    assert_eq!(
        m.nlp.jacobian_shape(),
        (rows - n_h * n, cols - n_h * n, m.nlp.jacobian_shape().2)
    );
    assert!(
        jnnz < rows * 8,
        "the Jacobian is sparse: {jnnz} nonzeros for {rows} rows"
    );
    let plant = PlantModel::new(PlantParams::from_building(&Building::office5()).unwrap());
    let p = MpcProblem::new(&plant, &separate).unwrap();
    let (rows, cols, jnnz) = p.nlp.jacobian_shape();
    println!("plant MPC N={n_h} d={d}: {cols} variables, {rows} rows, {jnnz} Jacobian nnz");
    let nx = 4 * n + 2;
    assert_eq!(cols, n_h * nx + n_h * d * nx + n_h * (n + 1) + n_h * 2 * n);
    // The plant's T_sc and T_sh are functions of its state: every limit is a row.
    assert_eq!(rows, n_h * d * nx + n_h * nx + n_h * (4 * n + 2));
    let m = MpcProblem::new(&plant, &merged).unwrap();
    let (m_rows, m_cols, _) = m.nlp.jacobian_shape();
    assert_eq!((m_rows, m_cols), (rows - n_h * nx, cols - n_h * nx));
}
