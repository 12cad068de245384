//! The renderer's own checks.

use super::*;

#[test]
fn coverage_is_the_overlap_fraction() {
    assert!((coverage(0.0, 1.0, 0.5, 1.5) - 0.5).abs() < 1e-6);
    assert_eq!(coverage(0.0, 1.0, 2.0, 3.0), 0.0);
    assert_eq!(coverage(0.0, 1.0, 0.5, 0.5), 1.0);
    assert!((periodic_coverage(9.0, 3.0, 0.0, 90.0) - 1.0 / 3.0).abs() < 1e-5);
    assert!((periodic_coverage(9.0, 3.0, 1.0, 2.0) - 1.0).abs() < 1e-6);
    assert_eq!(periodic_coverage(9.0, 3.0, 4.0, 8.0), 0.0);
}

#[test]
fn projection_and_ground_rays_agree() {
    let view =
        View::new(Pose { x: 10.0, y: 5.0, heading: 0.3 }, &CameraSpec::dashboard(CameraId::Center));
    for row in [70.0f32, 100.0, 150.0] {
        let b = view.b(row);
        let z = view.ground_z(b);
        let wx = view.x + view.fwd[0] * z;
        let wy = view.y + view.fwd[1] * z;
        let (u, v, _) = view.project(wx, wy, 0.0).expect("in front");
        assert!((u - view.cx).abs() < 1e-3 && (v - row).abs() < 1e-2, "row {row}: {u} {v}");
    }
    assert!(view.horizon_row() > 50.0 && view.horizon_row() < 60.0, "{}", view.horizon_row());
}
