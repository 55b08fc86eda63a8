//! Howard's policy iteration against the reference gaits, random gaits and damaged legs.

use super::*;
use crate::body::BodyPlan;
use crate::capabilities::Capabilities;

fn exact(caps: &Capabilities) -> Optimum {
    let model = Model::new(caps).unwrap();
    solve_exact(&model, &OptimumLimits::default())
        .unwrap()
        .expect("within the default limits")
}

#[test]
fn six_legged_defaults_optimum_is_the_tripod() {
    let caps = Capabilities::defaults(BodyPlan::Six);
    let optimum = exact(&caps);
    assert_eq!(optimum.gain.fitness(), 9.5, "{optimum:?}");
}
