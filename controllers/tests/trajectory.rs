//! The leader's trajectory generators.

use nalgebra::{SVector, Vector2, Vector3};
use tacit_controllers::manip::trajectory::{Obstacle, PotentialField, Waypoints};

#[test]
fn waypoints_pass_through_each_point_at_its_time_smoothly() {
    let pts = [
        (Vector3::new(0.0, 0.0, 0.0), 0.0),
        (Vector3::new(1.0, 0.5, 0.2), 4.0),
        (Vector3::new(2.0, -0.5, 0.2), 9.0),
        (Vector3::new(2.0, 1.0, 0.0), 12.0),
    ];
    let w = Waypoints::new(&pts).unwrap();
    for &(p, t) in &pts {
        let d = w.at(t);
        assert!((d.p - p).norm() < 1e-5, "at t = {t}: {:?} vs {p:?}", d.p);
        assert!(d.v.norm() < 1e-5 && d.a.norm() < 1e-4, "rest at each waypoint");
    }
    // Continuity, and v, a the derivatives of p (central differences).
    let h = 1e-3f32;
    let mut t = 0.01f32;
    while t < 12.0 {
        let (a, b, c) = (w.at(t - h), w.at(t), w.at(t + h));
        let v_fd = (c.p - a.p) / (2.0 * h);
        let a_fd = (c.v - a.v) / (2.0 * h);
        assert!((v_fd - b.v).norm() < 2e-3, "t = {t}: v {:?} vs {:?}", b.v, v_fd);
        assert!((a_fd - b.a).norm() < 2e-2, "t = {t}: a {:?} vs {:?}", b.a, a_fd);
        t += 0.37;
    }
    // Held before the start and after the end.
    assert_eq!(w.at(-1.0).p, pts[0].0);
    assert_eq!(w.at(100.0).p, pts[3].0);
}

#[test]
fn waypoints_refuse_bad_input() {
    let p = |x: f32| SVector::<f32, 1>::new(x);
    assert!(Waypoints::new(&[(p(0.0), 0.0)]).is_err());
    assert_eq!(Waypoints::new(&[(p(0.0), 0.0), (p(1.0), 0.0)]).unwrap_err().param, "waypoints.t_s");
    assert!(Waypoints::new(&[(p(0.0), 0.0), (p(f32::NAN), 1.0)]).is_err());
    let many: Vec<_> = (0..9).map(|i| (p(i as f32), i as f32)).collect();
    assert!(Waypoints::new(&many).is_err());
}

#[test]
fn potential_field_reaches_the_goal_around_obstacles() {
    let obstacles = [
        Obstacle { center: Vector2::new(2.0, 0.05), radius: 0.5 },
        Obstacle { center: Vector2::new(4.0, -0.3), radius: 0.4 },
    ];
    let goal = Vector2::new(6.0, 0.0);
    let mut f = PotentialField::new(Vector2::new(0.0, 0.0), goal, &obstacles, (0.5, 0.05), 0.6, (0.4, 0.5)).unwrap();
    let dt = 1e-3;
    let mut min_clearance = f32::INFINITY;
    let mut reached = None;
    for k in 0..60_000 {
        let d = f.step(dt);
        assert!(d.v.norm() <= 0.4 + 1e-5, "speed cap");
        assert!(d.a.norm() <= 0.5 + 1e-3, "acceleration cap: {}", d.a.norm());
        for o in &obstacles {
            min_clearance = min_clearance.min((d.p - o.center).norm() - o.radius);
        }
        if reached.is_none() && (d.p - goal).norm() < 0.01 {
            reached = Some(k as f32 * dt);
        }
    }
    assert!(reached.is_some(), "never reached the goal");
    assert!(min_clearance > 0.05, "came within {min_clearance} m of an obstacle");
}
