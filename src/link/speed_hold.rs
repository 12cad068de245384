//! Holding the car's speed while the expert only steers: after a takeover from the model, and
//! after an evaluation hands the car back, the link keeps the speed with its own cruise control
//! until the expert touches the throttle or the brake (the TUI then sends
//! [`LinkCommand::HoldSpeed(None)`](super::LinkCommand::HoldSpeed)). It lives in the link, not
//! the TUI, so that it runs at the simulator's rate and no redraw delays it.

use crate::sim::Controls;
use crate::sim::car::{CarParams, CruiseControl, MPS_PER_MPH};

/// The expert's command with throttle and brake replaced, while a speed is held.
#[derive(Debug, Clone, Default)]
pub struct SpeedHold {
    mph: Option<f64>,
    cruise: CruiseControl,
}

impl SpeedHold {
    /// Holds `mph`, or lets the expert's pedals through (`None`).
    pub fn set(&mut self, mph: Option<f64>) {
        if mph != self.mph {
            self.cruise.reset();
        }
        self.mph = mph;
    }

    /// What the car executes: `expert`'s steering, and the cruise control's throttle and brake
    /// toward the held speed (or `expert` unchanged when none is held). `dt` is the time since
    /// the previous call.
    pub fn apply(
        &mut self,
        car: &CarParams,
        expert: Controls,
        speed_mps: f64,
        dt: f64,
    ) -> Controls {
        match self.mph {
            Some(mph) => self.cruise.update_from_speed(
                car,
                speed_mps,
                mph * MPS_PER_MPH,
                expert.steering,
                dt,
            ),
            None => expert,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::car::Car;

    #[test]
    fn a_held_speed_is_kept_while_the_expert_steers_and_released_pedals_pass_through() {
        let params = CarParams::default();
        let mut car = Car::new(params, 0.0, 0.0, 0.0, 80.0 * MPS_PER_MPH);
        car.state.speed = 58.0 * MPS_PER_MPH;
        let mut hold = SpeedHold::default();
        hold.set(Some(58.0));
        let expert = Controls { steering: 0.02, throttle: 0.0, brake: 0.0 };
        for _ in 0..2000 {
            let c = hold.apply(&params, expert, car.state.speed, 0.01);
            assert_eq!(c.steering, 0.02, "steering is the expert's");
            car.step(c, 0.01);
        }
        let mph = car.state.speed / MPS_PER_MPH;
        assert!((mph - 58.0).abs() < 1.0, "held at {mph}");
        hold.set(None);
        assert_eq!(hold.apply(&params, expert, car.state.speed, 0.01), expert);
    }
}
