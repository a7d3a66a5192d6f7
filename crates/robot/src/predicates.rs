//! The predicates of docs/model.md §7.6, each evaluated from raw readings once per control cycle.

use crate::{Readings, Thresholds};

/// The predicates of one control cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Predicates {
    /// Back light ≥ N_T.
    pub in_nest: bool,
    /// The front whisker is pressed.
    pub front_bumper: bool,
    /// The back lever is pressed (the shared front input reads its maximum).
    pub back_bumper: bool,
    /// The last recorded gripper command was close.
    pub gripper_closed: bool,
    /// Front reading ≤ P_T (never while the back bumper masks the input).
    pub prey_near: bool,
    /// Front reading ≤ B_T (never while the back bumper masks the input).
    pub prey_in_gripper: bool,
    /// gripper_closed ∧ prey_in_gripper.
    pub have_prey: bool,
    /// front_bumper ∧ prey_in_gripper.
    pub hit_prey: bool,
    /// Time since the search phase began > T_L.
    pub timeout: bool,
}

impl Predicates {
    /// Evaluates every predicate. `gripper_closed` is the robot's record of its last
    /// completed gripper command; `timeout` is computed by the caller from its search timer.
    pub fn evaluate(r: &Readings, t: &Thresholds, gripper_closed: bool, timeout: bool) -> Predicates {
        let back_bumper = r.back_bumper();
        let prey_near = !back_bumper && r.front <= t.p_t;
        let prey_in_gripper = !back_bumper && r.front <= t.b_t;
        Predicates {
            in_nest: r.back >= t.n_t,
            front_bumper: r.front_bumper,
            back_bumper,
            gripper_closed,
            prey_near,
            prey_in_gripper,
            have_prey: gripper_closed && prey_in_gripper,
            hit_prey: r.front_bumper && prey_in_gripper,
            timeout,
        }
    }

    /// The recorded gripper state is open (the complement of `gripper_closed`).
    pub fn gripper_open(&self) -> bool {
        !self.gripper_closed
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::BUMPER_READING;

    const T: Thresholds = Thresholds { b_t: 60, p_t: 500, n_t: 700, front_sd: 3.0, back_sd: 3.0 };

    fn eval(front: u16, back: u16, bumper: bool, closed: bool) -> Predicates {
        Predicates::evaluate(&Readings { front, back, front_bumper: bumper }, &T, closed, false)
    }

    #[test]
    fn in_nest_is_back_light_at_or_above_n_t() {
        assert!(eval(800, 700, false, false).in_nest);
        assert!(!eval(800, 699, false, false).in_nest);
    }

    #[test]
    fn prey_near_and_in_gripper_compare_front_reading_to_thresholds() {
        let p = eval(500, 0, false, false);
        assert!(p.prey_near && !p.prey_in_gripper);
        let p = eval(501, 0, false, false);
        assert!(!p.prey_near);
        let p = eval(60, 0, false, false);
        assert!(p.prey_near && p.prey_in_gripper);
        assert!(!eval(61, 0, false, false).prey_in_gripper);
    }

    #[test]
    fn back_bumper_is_the_maximum_on_the_shared_input_and_masks_the_light_predicates() {
        let p = eval(BUMPER_READING, 0, false, true);
        assert!(p.back_bumper && !p.prey_near && !p.prey_in_gripper && !p.have_prey);
        assert!(!eval(1000, 0, false, true).back_bumper);
    }

    #[test]
    fn have_prey_needs_a_closed_gripper_and_hit_prey_needs_the_front_bumper() {
        assert!(eval(50, 0, false, true).have_prey);
        assert!(!eval(50, 0, false, false).have_prey);
        assert!(!eval(200, 0, false, true).have_prey);
        assert!(eval(50, 0, true, false).hit_prey);
        assert!(!eval(50, 0, false, false).hit_prey);
        assert!(!eval(200, 0, true, false).hit_prey);
        assert!(eval(50, 0, true, false).gripper_open());
    }

    #[test]
    fn timeout_is_passed_through() {
        let r = Readings { front: 800, back: 0, front_bumper: false };
        assert!(Predicates::evaluate(&r, &T, false, true).timeout);
        assert!(!Predicates::evaluate(&r, &T, false, false).timeout);
    }
}
