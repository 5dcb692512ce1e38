//! Tests of `Polytope`: vertices of boxes, simplices and rotated boxes, and the construction errors.

use rcbf_runtime::{DimensionError, Interval, Polytope, PolytopeError};

/// Whether two vertex lists are the same set (within `tol`, any order).
fn same_vertices(got: &[Vec<f64>], want: &[Vec<f64>], tol: f64) -> bool {
    let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol);
    got.len() == want.len()
        && want.iter().all(|w| got.iter().any(|g| close(g, w)))
        && got.iter().all(|g| want.iter().any(|w| close(g, w)))
}

fn corners(bx: &[Interval]) -> Vec<Vec<f64>> {
    let n = bx.len();
    (0..1u32 << n)
        .map(|mask| {
            (0..n)
                .map(|j| {
                    if mask >> j & 1 == 1 {
                        bx[j].hi
                    } else {
                        bx[j].lo
                    }
                })
                .collect()
        })
        .collect()
}

/// Rotation matrices (row-major) in 2-D and 3-D.
fn rot2(a: f64) -> Vec<f64> {
    vec![a.cos(), -a.sin(), a.sin(), a.cos()]
}

fn rot3(a: f64, b: f64) -> Vec<f64> {
    // R = Rz(a) * Rx(b).
    let (ca, sa, cb, sb) = (a.cos(), a.sin(), b.cos(), b.sin());
    let rz = [ca, -sa, 0.0, sa, ca, 0.0, 0.0, 0.0, 1.0];
    let rx = [1.0, 0.0, 0.0, 0.0, cb, -sb, 0.0, sb, cb];
    let mut r = vec![0.0; 9];
    for i in 0..3 {
        for j in 0..3 {
            r[i * 3 + j] = (0..3).map(|k| rz[i * 3 + k] * rx[k * 3 + j]).sum();
        }
    }
    r
}

/// The box `bx` rotated by `r`: `{z : R^T z in bx}`; returns the polytope and its vertices `R c`.
fn rotated_box(r: &[f64], bx: &[Interval]) -> (Polytope, Vec<Vec<f64>>) {
    let n = bx.len();
    let mut a = vec![0.0; 2 * n * n];
    let mut b = vec![0.0; 2 * n];
    for i in 0..n {
        for j in 0..n {
            // Row i of R^T is column i of R.
            a[i * n + j] = r[j * n + i];
            a[(n + i) * n + j] = -r[j * n + i];
        }
        b[i] = bx[i].hi;
        b[n + i] = -bx[i].lo;
    }
    let verts = corners(bx)
        .into_iter()
        .map(|c| {
            (0..n)
                .map(|i| (0..n).map(|j| r[i * n + j] * c[j]).sum())
                .collect()
        })
        .collect();
    (Polytope::new(n, a, b).unwrap(), verts)
}

#[test]
fn box_vertices_and_is_box() {
    for bx in [
        vec![Interval::new(-1.0, 2.0), Interval::new(0.5, 3.0)],
        vec![
            Interval::new(0.05, 0.15),
            Interval::new(4.0, 6.0),
            Interval::new(-3.0, -1.0),
        ],
    ] {
        let p = Polytope::from_box(&bx).unwrap();
        assert_eq!(p.dim(), bx.len());
        assert_eq!(p.rows(), 2 * bx.len());
        assert_eq!(p.is_box(), Some(&bx[..]));
        assert_eq!(p.bounding_box(), &bx[..]);
        assert!(same_vertices(&p.vertices(), &corners(&bx), 0.0));
        // The same box through `new` with shuffled and redundant +-unit rows is recognised as a box.
        let n = bx.len();
        let mut a = Vec::new();
        let mut b = Vec::new();
        for j in (0..n).rev() {
            let mut row = vec![0.0; n];
            row[j] = -1.0;
            a.extend_from_slice(&row);
            b.push(-bx[j].lo);
            row[j] = 1.0;
            a.extend_from_slice(&row);
            b.push(bx[j].hi + 1.0); // redundant
            a.extend_from_slice(&row);
            b.push(bx[j].hi);
        }
        let q = Polytope::new(n, a, b).unwrap();
        assert_eq!(q.is_box(), Some(&bx[..]));
        assert!(same_vertices(&q.vertices(), &corners(&bx), 0.0));
    }
    // A degenerate box (a point in three coordinates): deduplicated corners.
    let bx = vec![
        Interval::point(0.0),
        Interval::point(0.0),
        Interval::point(0.0),
        Interval::new(-0.5, 0.5),
    ];
    let p = Polytope::from_box(&bx).unwrap();
    assert!(same_vertices(
        &p.vertices(),
        &[vec![0.0, 0.0, 0.0, -0.5], vec![0.0, 0.0, 0.0, 0.5]],
        0.0
    ));
}

#[test]
fn simplex_vertices_and_bounding_box() {
    for n in [2usize, 3, 4] {
        // {z >= 0, sum z <= 2}.
        let mut a = Vec::new();
        let mut b = Vec::new();
        for j in 0..n {
            let mut row = vec![0.0; n];
            row[j] = -1.0;
            a.extend_from_slice(&row);
            b.push(0.0);
        }
        a.extend(std::iter::repeat_n(1.0, n));
        b.push(2.0);
        let p = Polytope::new(n, a, b).unwrap();
        assert!(p.is_box().is_none());
        let mut want = vec![vec![0.0; n]];
        for j in 0..n {
            let mut v = vec![0.0; n];
            v[j] = 2.0;
            want.push(v);
        }
        assert!(same_vertices(&p.vertices(), &want, 1e-12));
        for iv in p.bounding_box() {
            assert!(iv.lo <= 0.0 && iv.lo > -1e-6, "{iv:?}");
            assert!(iv.hi >= 2.0 && iv.hi < 2.0 + 1e-6, "{iv:?}");
        }
        // min_linear against the vertices.
        let c: Vec<f64> = (0..n).map(|j| j as f64 - 1.3).collect();
        let by_vertices = want
            .iter()
            .map(|v| v.iter().zip(&c).map(|(a, b)| a * b).sum::<f64>())
            .fold(f64::INFINITY, f64::min);
        let lp = p.min_linear(&c).unwrap();
        assert!((lp - by_vertices).abs() < 1e-8, "{lp} vs {by_vertices}");
    }
}

#[test]
fn rotated_boxes_2d_and_3d() {
    let bx2 = vec![Interval::new(-1.0, 2.0), Interval::new(0.5, 1.5)];
    for a in [0.3, 1.0, -2.2] {
        let (p, want) = rotated_box(&rot2(a), &bx2);
        assert!(p.is_box().is_none());
        assert!(same_vertices(&p.vertices(), &want, 1e-12));
        // The bounding box is the hull of the vertices (padded by at most ~1e-6).
        for j in 0..2 {
            let lo = want.iter().map(|v| v[j]).fold(f64::INFINITY, f64::min);
            let hi = want.iter().map(|v| v[j]).fold(f64::NEG_INFINITY, f64::max);
            let iv = p.bounding_box()[j];
            assert!(iv.lo <= lo && iv.lo > lo - 1e-6 && iv.hi >= hi && iv.hi < hi + 1e-6);
        }
    }
    let bx3 = vec![
        Interval::new(-1.0, 1.0),
        Interval::new(0.0, 2.0),
        Interval::new(10.0, 16.0),
    ];
    for (a, b) in [(0.4, 0.9), (2.0, -0.3)] {
        let (p, want) = rotated_box(&rot3(a, b), &bx3);
        assert_eq!(want.len(), 8);
        assert!(same_vertices(&p.vertices(), &want, 1e-12));
        for v in &want {
            assert!(p.contains(v, 1e-12));
        }
    }
    // A rotation by a multiple of pi/2 in exact arithmetic is still a rotated box with the right vertices.
    let (p, want) = rotated_box(&[0.0, -1.0, 1.0, 0.0], &bx2);
    assert!(same_vertices(&p.vertices(), &want, 1e-12));
}

#[test]
fn construction_errors() {
    // {z <= 0, -z <= -1}: empty.
    assert_eq!(
        Polytope::new(1, vec![1.0, -1.0], vec![0.0, -1.0]),
        Err(PolytopeError::Empty)
    );
    // The same, not recognisable as a box (a scaled row).
    assert_eq!(
        Polytope::new(1, vec![2.0, -1.0], vec![0.0, -1.0]),
        Err(PolytopeError::Empty)
    );
    // Empty in 2-D: a triangle cut away by a half-plane.
    assert_eq!(
        Polytope::new(
            2,
            vec![-1.0, 0.0, 0.0, -1.0, 1.0, 1.0, -1.0, -1.0],
            vec![0.0, 0.0, 1.0, -3.0]
        ),
        Err(PolytopeError::Empty)
    );
    // A half-space only: unbounded.
    assert!(matches!(
        Polytope::new(2, vec![1.0, 1.0], vec![1.0]),
        Err(PolytopeError::Unbounded { .. })
    ));
    // Bounded in coordinate 0 only: unbounded along 1.
    assert_eq!(
        Polytope::new(2, vec![1.0, 0.0, -1.0, 0.0], vec![1.0, 1.0]),
        Err(PolytopeError::Unbounded { coordinate: 1 })
    );
    // NaN and infinity.
    assert!(matches!(
        Polytope::new(1, vec![1.0, f64::NAN], vec![1.0, 1.0]),
        Err(PolytopeError::NonFinite { .. })
    ));
    assert!(matches!(
        Polytope::new(1, vec![1.0, -1.0], vec![f64::INFINITY, 1.0]),
        Err(PolytopeError::NonFinite { .. })
    ));
    assert!(matches!(
        Polytope::from_box(&[Interval::new(f64::NAN, 1.0)]),
        Err(PolytopeError::NonFinite { .. })
    ));
    assert_eq!(
        Polytope::from_box(&[Interval::new(0.0, 1.0), Interval::new(0.0, f64::INFINITY)]),
        Err(PolytopeError::Unbounded { coordinate: 1 })
    );
    assert_eq!(
        Polytope::from_box(&[Interval::new(1.0, 0.0)]),
        Err(PolytopeError::Empty)
    );
    // Shapes.
    assert!(matches!(
        Polytope::new(2, vec![1.0, 0.0, 1.0], vec![1.0, 1.0]),
        Err(PolytopeError::Dimension(DimensionError { .. }))
    ));
    assert!(matches!(
        Polytope::new(0, vec![], vec![]),
        Err(PolytopeError::Dimension(DimensionError { .. }))
    ));
    assert!(matches!(
        Polytope::from_box(&[]),
        Err(PolytopeError::Dimension(DimensionError { .. }))
    ));
    // Messages are specific.
    assert_eq!(PolytopeError::Empty.to_string(), "polytope is empty");
    assert_eq!(
        PolytopeError::Unbounded { coordinate: 2 }.to_string(),
        "polytope is unbounded along coordinate 2"
    );
}
