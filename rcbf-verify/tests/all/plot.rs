//! The slice pictures (feature `plot`: `cargo test -p rcbf-verify --features plot plot::`).
#![cfg(feature = "plot")]

use crate::common;

use rcbf_runtime::BarrierMethod;
use rcbf_verify::{verify, Config, PlotError, SliceOptions};

#[test]
fn slices_are_written_as_png_and_svg() {
    let model = common::funnel(0.5, BarrierMethod::MixedMonotone);
    let report = verify(&model, &Config::new().band(0.3).max_depth(10)).unwrap();
    let dir = std::env::temp_dir().join(format!("rcbf-verify-plot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("funnel.png");
    let svg = dir.join("funnel.svg");
    report
        .plot_slice(&model, &png, (0, 1), &SliceOptions::default())
        .unwrap();
    let zoom = SliceOptions {
        window: Some(((-0.5, 0.5), (0.0, 1.0))),
        barrier: Some(1),
        ..Default::default()
    };
    report.plot_slice(&model, &svg, (0, 1), &zoom).unwrap();
    let png_bytes = std::fs::read(&png).unwrap();
    assert_eq!(&png_bytes[1..4], b"PNG");
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg") && text.contains("proven") && text.contains("<rect"));
    // Errors: the extension, the coordinates, the window, the barrier, the length of `at`.
    let opts = SliceOptions::default();
    assert!(matches!(
        report.plot_slice(&model, dir.join("x.jpg"), (0, 1), &opts),
        Err(PlotError::Format(_))
    ));
    assert!(matches!(
        report.plot_slice(&model, &png, (0, 0), &opts),
        Err(PlotError::Coordinates(0, 0, 2))
    ));
    assert!(matches!(
        report.plot_slice(&model, &png, (0, 2), &opts),
        Err(PlotError::Coordinates(0, 2, 2))
    ));
    let bad = SliceOptions {
        window: Some(((1.0, 0.0), (0.0, 1.0))),
        ..Default::default()
    };
    assert_eq!(
        report.plot_slice(&model, &png, (0, 1), &bad),
        Err(PlotError::Window)
    );
    let bad = SliceOptions {
        barrier: Some(2),
        ..Default::default()
    };
    assert_eq!(
        report.plot_slice(&model, &png, (0, 1), &bad),
        Err(PlotError::Barrier(2, 2))
    );
    let bad = SliceOptions {
        at: Some(vec![0.0]),
        ..Default::default()
    };
    assert!(matches!(
        report.plot_slice(&model, &png, (0, 1), &bad),
        Err(PlotError::At {
            expected: 2,
            found: 1
        })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}
