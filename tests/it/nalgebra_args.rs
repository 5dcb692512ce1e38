//! nalgebra types in the API of the safety filter and the controller, as a user holds them: states, nominal
//! inputs, references and answers as `SVector`/`DVector` and their views, polytope data as `DMatrix`, `SMatrix`
//! and a strided view, the cost as a `Matrix3`. Every such method is called on two copies of the same filter
//! or controller for the shoulder exoskeleton (six states, three inputs, three parameters; MM and affine rows),
//! once with slices and once with nalgebra types, and every answer must be the same to the bit.

use rcbf::nalgebra::{DMatrix, DVector, Matrix2x3, Matrix3, SMatrix, SVector, Vector3, Vector6};
use rcbf::{ControlStatus, Cost, DimensionError, Model, Polytope, RobustController, SafetyFilter};
use rcbf_models::{Shoulder, ShoulderAffine};

/// States inside the safe set and near its edge (joint 1 at 0.9 rad moving outward at 1 rad/s), with nominal
/// inputs that push outward.
fn cases() -> Vec<([f64; 6], [f64; 3])> {
    vec![
        ([0.3, -0.2, 0.5, 0.4, -0.6, 0.1], [5.0, -3.0, 8.0]),
        ([0.9, 0.0, -0.5, 1.0, 0.2, -0.3], [-20.0, 4.0, 1.0]),
        ([-0.4, 0.7, 0.1, -1.5, 0.9, 2.0], [12.0, -12.0, 0.5]),
        ([0.0; 6], [0.0; 3]),
    ]
}

/// $\Theta$: the declared box $[2, 4]^3$ cut by $\theta_1 + \theta_2 + \theta_3 \le 10$ (rows of $A$ in
/// row-major order).
const THETA_A: [f64; 21] = [
    1.0, 0.0, 0.0, //
    0.0, 1.0, 0.0, //
    0.0, 0.0, 1.0, //
    -1.0, 0.0, 0.0, //
    0.0, -1.0, 0.0, //
    0.0, 0.0, -1.0, //
    1.0, 1.0, 1.0,
];
const THETA_B: [f64; 7] = [4.0, 4.0, 4.0, -2.0, -2.0, -2.0, 10.0];

/// $\Theta_d$: the declared box $[-1, 1]^3$ cut by $\dot\theta_1 - \dot\theta_2 \le 1.5$.
const RATE_A: [f64; 21] = [
    1.0, 0.0, 0.0, //
    0.0, 1.0, 0.0, //
    0.0, 0.0, 1.0, //
    -1.0, 0.0, 0.0, //
    0.0, -1.0, 0.0, //
    0.0, 0.0, -1.0, //
    1.0, -1.0, 0.0,
];
const RATE_B: [f64; 7] = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.5];

/// $\mathcal U$: the declared box $[-20, 20]^3$ cut by $|u_1 + u_2 + u_3| \le 30$ and $u_1 - u_3 \le 25$.
const INPUT_A: [f64; 27] = [
    1.0, 0.0, 0.0, //
    0.0, 1.0, 0.0, //
    0.0, 0.0, 1.0, //
    -1.0, 0.0, 0.0, //
    0.0, -1.0, 0.0, //
    0.0, 0.0, -1.0, //
    1.0, 1.0, 1.0, //
    -1.0, -1.0, -1.0, //
    1.0, 0.0, -1.0,
];
const INPUT_B: [f64; 9] = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0, 30.0, 30.0, 25.0];

/// A symmetric positive definite cost (row-major).
const H: [f64; 9] = [2.0, 0.5, 0.0, 0.5, 1.0, 0.2, 0.0, 0.2, 3.0];

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn status_bits(s: &Result<ControlStatus, rcbf::FilterError>) -> String {
    match s {
        Ok(ControlStatus::Solved) => "solved".into(),
        Ok(ControlStatus::Fallback { worst_margin }) => {
            format!("fallback {:x}", worst_margin.to_bits())
        }
        Err(e) => format!("error {e}"),
    }
}

/// The three polytopes, built from slices (row-major `Vec`s) and from nalgebra data: $\Theta$ from a `DMatrix`
/// and a `DVector`, $\Theta_d$ from a strided view into a larger matrix and a vector view, $\mathcal U$ from
/// an `SMatrix` and an `SVector`. nalgebra stores column-major; the constructors must read by index.
fn polytopes() -> ([Polytope; 3], [Polytope; 3]) {
    let slices = [
        Polytope::new(3, THETA_A.to_vec(), THETA_B.to_vec()).unwrap(),
        Polytope::new(3, RATE_A.to_vec(), RATE_B.to_vec()).unwrap(),
        Polytope::new(3, INPUT_A.to_vec(), INPUT_B.to_vec()).unwrap(),
    ];
    let theta = DMatrix::from_row_slice(7, 3, &THETA_A);
    // Θ_d's rows inside a 9 x 5 matrix: the view has a column stride of 9, not 7.
    let mut big = DMatrix::from_element(9, 5, f64::NAN);
    big.view_mut((1, 2), (7, 3))
        .copy_from(&DMatrix::from_row_slice(7, 3, &RATE_A));
    let rate_b = DVector::from_iterator(9, [f64::NAN].into_iter().chain(RATE_B).chain([f64::NAN]));
    let input = SMatrix::<f64, 9, 3>::from_row_slice(&INPUT_A);
    let nalgebra = [
        Polytope::from_matrix(&theta, &DVector::from_row_slice(&THETA_B)).unwrap(),
        Polytope::from_matrix(&big.view((1, 2), (7, 3)), &rate_b.rows(1, 7)).unwrap(),
        Polytope::from_matrix(&input, &SVector::<f64, 9>::from_row_slice(&INPUT_B)).unwrap(),
    ];
    (slices, nalgebra)
}

#[test]
fn polytopes_and_costs_from_nalgebra_equal_their_row_major_forms() {
    let (slices, nalgebra) = polytopes();
    for (s, n) in slices.iter().zip(&nalgebra) {
        assert_eq!(s, n);
        assert_eq!(bits(s.a()), bits(n.a()));
    }
    // A cost that is not symmetric shows the order: row-major, as Cost::Constant takes it.
    let h = Cost::from_matrix(&Matrix3::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0)).unwrap();
    assert!(matches!(h, Cost::Constant(v) if v == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]));
    let view = DMatrix::from_row_slice(3, 3, &H);
    assert!(
        matches!(Cost::from_matrix(&view.view((0, 0), (3, 3))).unwrap(), Cost::Constant(v) if v == H)
    );
    assert_eq!(
        Cost::from_matrix(&Matrix2x3::<f64>::zeros()).unwrap_err(),
        DimensionError {
            what: "cost matrix columns (a square matrix)",
            expected: 2,
            found: 3,
        }
    );
}

/// The filter for `model` driven with slices and with nalgebra types: sets, assembled rows, filtered inputs and
/// margins.
fn filter_agrees<M: Model + Clone>(model: M) {
    let (slices, nalgebra) = polytopes();
    let mut f_slice = SafetyFilter::new(model.clone()).unwrap();
    let mut f_nalg = SafetyFilter::new(model).unwrap();
    let [t, r, u] = slices;
    f_slice.set_param_polytope(t).unwrap();
    f_slice.set_rate_polytope(r).unwrap();
    f_slice.set_input_polytope(u).unwrap();
    let [t, r, u] = nalgebra;
    f_nalg.set_param_polytope(t).unwrap();
    f_nalg.set_rate_polytope(r).unwrap();
    f_nalg.set_input_polytope(u).unwrap();
    let mut solved = 0;
    for (x, k) in cases() {
        // The state as an SVector, the nominal input as a DVector, the answer into an SVector.
        let rows_s = f_slice.assemble(&x).unwrap();
        let rows_n = f_nalg.assemble(&Vector6::from_row_slice(&x)).unwrap();
        assert_eq!(rows_s, rows_n);
        let mut us = [0.0; 3];
        let mut un = Vector3::zeros();
        let ss = f_slice.filter(&x[..], &k[..], &mut us[..]);
        let sn = f_nalg.filter(&Vector6::from(x), &DVector::from_row_slice(&k), &mut un);
        assert_eq!(status_bits(&ss), status_bits(&sn), "at {x:?}");
        assert_eq!(bits(&us), bits(un.as_slice()), "at {x:?}");
        solved += usize::from(matches!(ss, Ok(ControlStatus::Solved)));
        // Views: the state out of a longer DVector, the answer into a mutable view of a longer buffer.
        let long = DVector::from_iterator(8, x.into_iter().chain([f64::NAN, f64::NAN]));
        let mut buf = DVector::from_element(5, f64::NAN);
        let sv = f_nalg.filter(&long.rows(0, 6), &Vector3::from(k), &mut buf.rows_mut(1, 3));
        assert_eq!(status_bits(&ss), status_bits(&sv));
        assert_eq!(bits(&us), bits(&buf.as_slice()[1..4]));
        for i in 0..3 {
            assert_eq!(
                f_slice.margin(i, &us).unwrap().to_bits(),
                f_nalg.margin(i, &Vector3::from(us)).unwrap().to_bits()
            );
            assert_eq!(f_slice.affine_row(i), f_nalg.affine_row(i));
        }
    }
    assert!(
        solved > 0,
        "no step was solved: the comparison would be vacuous"
    );
}

/// The controller for `model` driven with slices and with nalgebra types: the cost, the assembled rows, the
/// control steps (with δ) and the margins.
fn controller_agrees<M: Model + Clone>(model: M) {
    let (slices, nalgebra) = polytopes();
    let mut cs = RobustController::new(model.clone()).unwrap();
    let mut cn = RobustController::new(model).unwrap();
    cs.set_cost(Cost::Constant(H.to_vec())).unwrap();
    cn.set_cost(Cost::from_matrix(&Matrix3::from_row_slice(&H)).unwrap())
        .unwrap();
    let [t, r, u] = slices;
    cs.set_param_polytope(t).unwrap();
    cs.set_rate_polytope(r).unwrap();
    cs.set_input_polytope(u).unwrap();
    let [t, r, u] = nalgebra;
    cn.set_param_polytope(t).unwrap();
    cn.set_rate_polytope(r).unwrap();
    cn.set_input_polytope(u).unwrap();
    let mut solved = 0;
    for (x, reference) in cases() {
        cs.assemble(&x).unwrap();
        cn.assemble(&DVector::from_row_slice(&x)).unwrap();
        for i in 0..3 {
            assert_eq!(cs.mm_row(i), cn.mm_row(i));
            assert_eq!(cs.affine_row(i), cn.affine_row(i));
        }
        let mut us = vec![0.0; 3];
        let mut un = DVector::zeros(3);
        let ss = cs.control(&x, &reference, &mut us);
        let sn = cn.control(&Vector6::from(x), &Vector3::from(reference), &mut un);
        assert_eq!(status_bits(&ss), status_bits(&sn), "at {x:?}");
        assert_eq!(bits(&us), bits(un.as_slice()), "at {x:?}");
        assert_eq!(cs.delta().to_bits(), cn.delta().to_bits());
        solved += usize::from(matches!(ss, Ok(ControlStatus::Solved)));
        for i in 0..3 {
            assert_eq!(
                cs.margin(i, &us[..]).unwrap().to_bits(),
                cn.margin(i, &un.rows(0, 3)).unwrap().to_bits()
            );
        }
    }
    assert!(
        solved > 0,
        "no step was solved: the comparison would be vacuous"
    );
}

#[test]
fn the_filter_answers_nalgebra_arguments_as_slices_to_the_bit() {
    filter_agrees(Shoulder::default());
    filter_agrees(ShoulderAffine::default());
}

#[test]
fn the_controller_answers_nalgebra_arguments_as_slices_to_the_bit() {
    controller_agrees(Shoulder::default());
    controller_agrees(ShoulderAffine::default());
}
