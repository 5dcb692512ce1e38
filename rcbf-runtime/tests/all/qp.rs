//! Tests of the safety-filter QP against closed forms, sampling and error cases.

use rcbf_runtime::{DimensionError, FilterQp, Interval, QpError, RobustRow};

/// SplitMix64: a small deterministic generator (no external dependency).
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unif(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unif()
    }
    fn log_range(&mut self, a: f64, b: f64) -> f64 {
        10f64.powf(self.range(a, b))
    }
    fn sign(&mut self) -> f64 {
        if self.unif() < 0.5 {
            -1.0
        } else {
            1.0
        }
    }
}

fn row_lhs(g_lo: &[f64], g_hi: &[f64], u: &[f64]) -> f64 {
    u.iter()
        .zip(g_lo.iter().zip(g_hi))
        .map(|(&u, (&l, &h))| (l * u).min(h * u))
        .sum()
}

/// A random box: symmetric ACC-like, or random with magnitudes over several decades. The inputs of one box share
/// a magnitude within a factor of 10 (the objective ½‖u − k‖² resolves every input only relative to the largest
/// input scale, see the documentation of `rcbf_runtime::qp`).
fn random_box(rng: &mut Rng, m: usize) -> Vec<Interval> {
    let base = rng.range(-3.0, 4.0);
    (0..m)
        .map(|_| {
            let a = rng.log_range(base - 0.5, base + 0.5);
            match (rng.unif() * 4.0) as u32 {
                0 if m == 1 => Interval::new(-4855.95, 4855.95),
                0 | 1 => Interval::new(-a, a),
                2 => {
                    // Box on one side of 0.
                    let lo = rng.range(0.05, 0.9) * a * rng.sign();
                    let (lo, hi) = if lo < 0.0 { (-a, lo) } else { (lo, a) };
                    Interval::new(lo, hi)
                }
                _ => {
                    let x = rng.range(-a, a);
                    let y = rng.range(-a, a);
                    Interval::new(x.min(y), x.max(y))
                }
            }
        })
        .collect()
}

/// The largest scale max_j max(|lo_j|, |hi_j|) of a box.
fn box_scale(bx: &[Interval]) -> f64 {
    bx.iter()
        .map(|b| b.lo.abs().max(b.hi.abs()))
        .fold(0.0, f64::max)
}

/// A random interval [g_lo, g_hi] of magnitude `mag`: a point, a sign-definite or a sign-indefinite interval.
fn random_g(rng: &mut Rng, mag: f64) -> (f64, f64) {
    let a = rng.range(-mag, mag);
    match (rng.unif() * 4.0) as u32 {
        0 => (a, a),
        1 => {
            let b = a * rng.range(0.5, 1.0);
            (a.min(b), a.max(b))
        }
        _ => {
            let b = rng.range(-mag, mag);
            (a.min(b), a.max(b))
        }
    }
}

fn clip(v: f64, b: Interval) -> f64 {
    v.clamp(b.lo, b.hi)
}

/// Closed form for one input: the feasible set {u in [lo, hi] : min(gl u, gh u) >= rhs} is an interval
/// (possibly empty); the answer is the projection of k onto it.
fn closed_form_1d(k: f64, b: Interval, gl: f64, gh: f64, rhs: f64) -> Option<f64> {
    // u >= 0 part: gl u >= rhs.
    let pos = if gl > 0.0 {
        Some(((rhs / gl).max(0.0), f64::INFINITY))
    } else if gl < 0.0 {
        if rhs <= 0.0 {
            Some((0.0, rhs / gl))
        } else {
            None
        }
    } else if rhs <= 0.0 {
        Some((0.0, f64::INFINITY))
    } else {
        None
    };
    // u <= 0 part: gh u >= rhs.
    let neg = if gh < 0.0 {
        Some((f64::NEG_INFINITY, (rhs / gh).min(0.0)))
    } else if gh > 0.0 {
        if rhs <= 0.0 {
            Some((rhs / gh, 0.0))
        } else {
            None
        }
    } else if rhs <= 0.0 {
        Some((f64::NEG_INFINITY, 0.0))
    } else {
        None
    };
    let (a, c) = match (pos, neg) {
        (Some(p), Some(n)) => (p.0.min(n.0), p.1.max(n.1)),
        (Some(p), None) => p,
        (None, Some(n)) => n,
        (None, None) => return None,
    };
    let (a, c) = (a.max(b.lo), c.min(b.hi));
    if a > c {
        None
    } else {
        Some(k.clamp(a, c))
    }
}

#[test]
fn no_active_rows_returns_clipped_nominal() {
    let mut rng = Rng(1);
    for m in 1..=3 {
        for n_rows in [0usize, 2] {
            let bx = random_box(&mut rng, m);
            let mut qp = FilterQp::new(m, n_rows, &bx).unwrap();
            for _ in 0..200 {
                let bx = random_box(&mut rng, m);
                qp.set_input_box(&bx).unwrap();
                let k: Vec<f64> = bx
                    .iter()
                    .map(|b| {
                        let w = b.hi - b.lo;
                        rng.range(b.lo - w, b.hi + w)
                    })
                    .collect();
                // Rows that hold everywhere in the box with a wide margin.
                let g: Vec<(Vec<f64>, Vec<f64>, f64)> = (0..n_rows)
                    .map(|_| {
                        let (lo, hi): (Vec<f64>, Vec<f64>) =
                            (0..m).map(|_| random_g(&mut rng, 1.0)).unzip();
                        let worst: f64 = bx
                            .iter()
                            .zip(lo.iter().zip(&hi))
                            .map(|(b, (&l, &h))| {
                                (l * b.lo).min(h * b.lo).min(l * b.hi).min(h * b.hi)
                            })
                            .sum();
                        (lo, hi, worst - 1.0)
                    })
                    .collect();
                let rows: Vec<RobustRow> = g
                    .iter()
                    .map(|(lo, hi, rhs)| RobustRow {
                        g_lo: lo.to_vec(),
                        g_hi: hi.to_vec(),
                        rhs: *rhs,
                    })
                    .collect();
                let u = qp.solve(&k, &rows).unwrap().to_vec();
                let size = box_scale(&bx);
                for j in 0..m {
                    let want = clip(k[j], bx[j]);
                    assert!(
                        (u[j] - want).abs() <= 1e-6 * size,
                        "m={m} j={j}: u={:?} k={k:?} box={bx:?} rows={g:?} it={}",
                        u,
                        qp.iterations()
                    );
                }
            }
        }
    }
}

#[test]
fn one_input_matches_closed_form() {
    let mut rng = Rng(2);
    let mut qp = FilterQp::new(1, 1, &[Interval::new(-1.0, 1.0)]).unwrap();
    let (mut solved, mut infeasible, mut active) = (0, 0, 0);
    for inst in 0..3000 {
        let acc = inst % 2 == 0;
        let b = if acc {
            Interval::new(-4855.95, 4855.95)
        } else {
            random_box(&mut rng, 1)[0]
        };
        let (gl, gh) = if acc {
            // L_g h = -T_c / mass with T_c = 1.8 and an uncertain mass in [1500, 1800] kg (~1e-3).
            (-1.8 / 1500.0, -1.8 / 1800.0)
        } else {
            let mag = rng.log_range(-4.0, 2.0);
            random_g(&mut rng, mag)
        };
        // Box size: the scale max(|lo|, |hi|) of the input (the unit of the QP's scaled variables).
        let size = box_scale(&[b]);
        let u_ref = rng.range(b.lo, b.hi);
        // Mostly feasible (rhs below the value at a point of the box), sometimes infeasible.
        let scale = gl.abs().max(gh.abs()) * size;
        let rhs = (gl * u_ref).min(gh * u_ref) + scale * rng.range(-0.5, 0.15);
        let k = rng.range(b.lo - 0.5 * size, b.hi + 0.5 * size);
        qp.set_input_box(&[b]).unwrap();
        let row = RobustRow {
            g_lo: vec![gl],
            g_hi: vec![gh],
            rhs,
        };
        let got = qp.solve(&[k], &[row]);
        match closed_form_1d(k, b, gl, gh, rhs) {
            Some(want) => {
                let u = got.unwrap_or_else(|e| {
                    panic!(
                        "instance {inst}: {e} (b={b:?} g=[{gl},{gh}] rhs={rhs} k={k} want={want})"
                    )
                })[0];
                assert!(
                    (u - want).abs() <= 1e-6 * size,
                    "instance {inst}: u={u} want={want} (b={b:?} g=[{gl},{gh}] rhs={rhs} k={k})"
                );
                solved += 1;
                if (want - clip(k, b)).abs() > 1e-3 * size {
                    active += 1;
                }
            }
            None => {
                assert_eq!(got, Err(QpError::Infeasible), "instance {inst}");
                infeasible += 1;
            }
        }
    }
    // The instance mix exercises all cases.
    assert!(
        solved >= 2000 && active >= 500 && infeasible >= 50,
        "{solved} {active} {infeasible}"
    );
}

fn objective(u: &[f64], k: &[f64]) -> f64 {
    0.5 * u.iter().zip(k).map(|(a, b)| (a - b) * (a - b)).sum::<f64>()
}

#[test]
fn multi_input_is_feasible_and_optimal_against_samples() {
    let mut rng = Rng(3);
    for m in [2usize, 3] {
        for n_rows in 1..=3usize {
            let mut qp = FilterQp::new(m, n_rows, &random_box(&mut rng, m)).unwrap();
            for inst in 0..40 {
                let bx = random_box(&mut rng, m);
                qp.set_input_box(&bx).unwrap();
                let u_ref: Vec<f64> = bx.iter().map(|b| rng.range(b.lo, b.hi)).collect();
                let mut data = Vec::new();
                for _ in 0..n_rows {
                    let mag = rng.log_range(-3.0, 1.0);
                    let (lo, hi): (Vec<f64>, Vec<f64>) =
                        (0..m).map(|_| random_g(&mut rng, mag)).unzip();
                    let scale: f64 = bx
                        .iter()
                        .zip(lo.iter().zip(&hi))
                        .map(|(b, (l, h))| l.abs().max(h.abs()) * (b.hi - b.lo))
                        .sum();
                    // Feasible at u_ref with some slack.
                    let rhs = row_lhs(&lo, &hi, &u_ref) - scale * rng.range(0.0, 0.3);
                    data.push((lo, hi, rhs));
                }
                let rows: Vec<RobustRow> = data
                    .iter()
                    .map(|(lo, hi, rhs)| RobustRow {
                        g_lo: lo.to_vec(),
                        g_hi: hi.to_vec(),
                        rhs: *rhs,
                    })
                    .collect();
                let k: Vec<f64> = bx
                    .iter()
                    .map(|b| {
                        let w = b.hi - b.lo;
                        rng.range(b.lo - w, b.hi + w)
                    })
                    .collect();
                let u = qp
                    .solve(&k, &rows)
                    .unwrap_or_else(|e| panic!("m={m} r={n_rows} inst={inst}: {e}"))
                    .to_vec();
                for (j, b) in bx.iter().enumerate() {
                    assert!(
                        b.lo <= u[j] && u[j] <= b.hi,
                        "box {j}: {} not in {b:?}",
                        u[j]
                    );
                }
                for (lo, hi, rhs) in &data {
                    let lhs = row_lhs(lo, hi, &u);
                    assert!(lhs >= rhs - 1e-9 * rhs.abs().max(1.0), "row: {lhs} < {rhs}");
                }
                // Random feasible points (u_ref, points between u_ref and the box corners/k, uniform samples).
                let mut samples = vec![u_ref.clone()];
                let mut tries = 0;
                while samples.len() < 250 && tries < 200_000 {
                    tries += 1;
                    let v: Vec<f64> = if tries % 2 == 0 {
                        bx.iter().map(|b| rng.range(b.lo, b.hi)).collect()
                    } else {
                        // Near the answer: small perturbations probe local optimality.
                        bx.iter()
                            .zip(&u)
                            .map(|(b, &uj)| {
                                let w = (b.hi - b.lo) * rng.log_range(-4.0, -1.0);
                                (uj + rng.range(-w, w)).clamp(b.lo, b.hi)
                            })
                            .collect()
                    };
                    if data.iter().all(|(lo, hi, rhs)| row_lhs(lo, hi, &v) >= *rhs) {
                        samples.push(v);
                    }
                }
                assert!(
                    samples.len() >= 200,
                    "only {} feasible samples",
                    samples.len()
                );
                let f_u = objective(&u, &k);
                let smax = box_scale(&bx);
                for v in &samples {
                    let f_v = objective(v, &k);
                    assert!(
                        f_u <= f_v + 1e-7 * smax * smax,
                        "m={m} r={n_rows} inst={inst}: sample {v:?} has {f_v} < {f_u} (u={u:?})"
                    );
                }
            }
        }
    }
}

#[test]
fn infeasible_instances_are_errors() {
    let bx = [Interval::new(-1.0, 1.0)];
    // A single row that needs more than the box allows: detected before Clarabel.
    let mut qp = FilterQp::new(1, 1, &bx).unwrap();
    let row = RobustRow {
        g_lo: vec![1.0],
        g_hi: vec![1.0],
        rhs: 2.0,
    };
    assert_eq!(qp.solve(&[0.0], &[row]), Err(QpError::Infeasible));
    // A zero row with a positive right-hand side.
    let row = RobustRow {
        g_lo: vec![0.0],
        g_hi: vec![0.0],
        rhs: 1e-3,
    };
    assert_eq!(qp.solve(&[0.0], &[row]), Err(QpError::Infeasible));
    // Two rows, each feasible alone, jointly infeasible (u >= 0.6 and u <= 0.4): Clarabel's certificate.
    let mut qp = FilterQp::new(1, 2, &bx).unwrap();
    let rows = [
        RobustRow {
            g_lo: vec![1.0],
            g_hi: vec![1.0],
            rhs: 0.6,
        },
        RobustRow {
            g_lo: vec![-1.0],
            g_hi: vec![-1.0],
            rhs: -0.4,
        },
    ];
    assert_eq!(qp.solve(&[0.0], &rows), Err(QpError::Infeasible));
    // The same QP solves again afterwards.
    let rows = [
        RobustRow {
            g_lo: vec![1.0],
            g_hi: vec![1.0],
            rhs: 0.3,
        },
        RobustRow {
            g_lo: vec![-1.0],
            g_hi: vec![-1.0],
            rhs: -0.4,
        },
    ];
    let u = qp.solve(&[0.0], &rows).unwrap()[0];
    assert!((u - 0.3).abs() < 1e-7, "{u}");
    assert!(qp.iterations() > 0);
}

#[test]
fn degenerate_rows() {
    let bx = [Interval::new(-2.0, 3.0), Interval::new(-1.0, 1.0)];
    let mut qp = FilterQp::new(2, 1, &bx).unwrap();
    // Zero row with rhs <= 0: no constraint.
    let row = RobustRow {
        g_lo: vec![0.0, 0.0],
        g_hi: vec![0.0, 0.0],
        rhs: 0.0,
    };
    let u = qp.solve(&[5.0, -0.5], &[row]).unwrap();
    assert!(
        (u[0] - 3.0).abs() < 1e-7 && (u[1] + 0.5).abs() < 1e-7,
        "{u:?}"
    );
    // Sign-indefinite gain with rhs = 0: min(-u0, u0) >= 0 forces u0 = 0 (feasible only on the boundary).
    let row = RobustRow {
        g_lo: vec![-1.0, 0.0],
        g_hi: vec![1.0, 0.0],
        rhs: 0.0,
    };
    let u = qp.solve(&[1.0, 0.25], &[row]).unwrap();
    assert!(u[0].abs() < 1e-7 && (u[1] - 0.25).abs() < 1e-7, "{u:?}");
    // A point box.
    qp.set_input_box(&[Interval::point(1.5), Interval::new(-1.0, 1.0)])
        .unwrap();
    let row = RobustRow {
        g_lo: vec![1.0, 1.0],
        g_hi: vec![1.0, 1.0],
        rhs: 1.0,
    };
    let u = qp.solve(&[0.0, 0.0], &[row]).unwrap();
    assert!((u[0] - 1.5).abs() < 1e-7 && u[1].abs() < 1e-7, "{u:?}");
}

#[test]
fn invalid_inputs_are_typed_errors() {
    let bx = [Interval::new(-1.0, 1.0), Interval::new(-2.0, 2.0)];
    assert!(matches!(
        FilterQp::new(2, 1, &bx[..1]),
        Err(QpError::Dimension(DimensionError {
            what: "input_box",
            expected: 2,
            found: 1
        }))
    ));
    assert!(matches!(
        FilterQp::new(0, 1, &[]),
        Err(QpError::Dimension(DimensionError { .. }))
    ));
    assert_eq!(
        FilterQp::new(1, 1, &[Interval::new(1.0, -1.0)]).err(),
        Some(QpError::InvalidBox {
            input: 0,
            lo: 1.0,
            hi: -1.0
        })
    );
    assert!(matches!(
        FilterQp::new(1, 1, &[Interval::new(f64::NEG_INFINITY, 1.0)]),
        Err(QpError::InvalidBox { input: 0, .. })
    ));
    let mut qp = FilterQp::new(2, 1, &bx).unwrap();
    assert_eq!(qp.n_input(), 2);
    assert_eq!(qp.n_rows(), 1);
    assert!(matches!(
        qp.set_input_box(&[Interval::new(0.0, 1.0), Interval::new(0.0, f64::NAN)]),
        Err(QpError::InvalidBox { input: 1, .. })
    ));
    let ok = RobustRow {
        g_lo: vec![1.0, 1.0],
        g_hi: vec![1.0, 2.0],
        rhs: -10.0,
    };
    let nan_rhs = RobustRow {
        rhs: f64::NAN,
        ..ok.clone()
    };
    assert_eq!(
        qp.solve(&[0.0, 0.0], &[nan_rhs]),
        Err(QpError::NonFinite {
            what: "rows[0].rhs".to_string()
        })
    );
    let bad_g = RobustRow {
        g_hi: vec![1.0, f64::INFINITY],
        ..ok.clone()
    };
    assert_eq!(
        qp.solve(&[0.0, 0.0], &[bad_g]),
        Err(QpError::NonFinite {
            what: "rows[0].g_hi[1]".to_string()
        })
    );
    assert_eq!(
        qp.solve(&[0.0, f64::NAN], std::slice::from_ref(&ok)),
        Err(QpError::NonFinite {
            what: "u_nominal[1]".to_string()
        })
    );
    let swapped = RobustRow {
        g_lo: vec![1.0, 3.0],
        ..ok.clone()
    };
    assert_eq!(
        qp.solve(&[0.0, 0.0], &[swapped]),
        Err(QpError::InvalidRow {
            row: 0,
            input: 1,
            g_lo: 3.0,
            g_hi: 2.0
        })
    );
    assert_eq!(
        qp.solve(&[0.0], std::slice::from_ref(&ok)),
        Err(QpError::Dimension(DimensionError {
            what: "u_nominal",
            expected: 2,
            found: 1
        }))
    );
    assert_eq!(
        qp.solve(&[0.0, 0.0], &[ok.clone(), ok.clone()]),
        Err(QpError::Dimension(DimensionError {
            what: "rows",
            expected: 1,
            found: 2
        }))
    );
    let short = RobustRow {
        g_lo: vec![1.0],
        ..ok.clone()
    };
    assert!(matches!(
        qp.solve(&[0.0, 0.0], &[short]),
        Err(QpError::Dimension(DimensionError {
            expected: 2,
            found: 1,
            ..
        }))
    ));
    // Errors leave the QP usable.
    let u = qp.solve(&[0.5, -3.0], std::slice::from_ref(&ok)).unwrap();
    assert!(
        (u[0] - 0.5).abs() < 1e-7 && (u[1] + 2.0).abs() < 1e-7,
        "{u:?}"
    );
    // Messages are lowercase and specific.
    let msg = QpError::NonFinite {
        what: "rows[0].rhs".into(),
    }
    .to_string();
    assert_eq!(msg, "non-finite value in rows[0].rhs");
    assert!(QpError::Infeasible
        .to_string()
        .starts_with("safety-filter qp"));
}
