//! Backlash: after a move, the settling passes that put every joint on its side of the play
//! (see the module docs of [`super`]). A pass settles the robot with the servos' rests offset to
//! the guessed sides, then reads each joint's load from its spring: a load beyond the joint's
//! friction holds the link on the load's side, a smaller one leaves it on the side it was driven
//! from. Passes repeat until no side changes; a side still changing after
//! `SimSettings::max_backlash_passes` passes is [`PhysicsError::BacklashUnresolved`].

use super::{PhysicalRobot, PhysicsError};

/// How the backlash came to rest.
pub(super) struct Settled {
    /// Settling passes taken (1 + the side changes resolved).
    pub passes: usize,
    /// Steps taken by all the passes.
    pub settle_steps: usize,
}

impl PhysicalRobot {
    /// Settles at drive positions `q` and resolves the play, starting from the sides the
    /// `predicted` static loads suggest.
    pub(super) fn resolve_backlash(
        &mut self,
        q: &[f64],
        predicted: &[f64],
    ) -> Result<Settled, PhysicsError> {
        let trailing = self.trailing_sides();
        let mut sides = self.first_guess_sides(predicted, &trailing);
        // Per joint: whether a pass found its load beyond friction with the link on the trailing
        // side, which the link then left for good (see `read_sides`).
        let mut pushed_off = vec![false; sides.len()];
        let mut settle_steps = 0;
        let mut passes = 0;
        loop {
            passes += 1;
            self.offsets = sides.clone();
            self.set_rests(q);
            if self.settings.warm_start {
                self.place_at_equilibrium(q, predicted);
            }
            settle_steps += self.settle(q)?;
            let Some(m) = self.read_sides(q, &trailing, &mut sides, &mut pushed_off) else {
                return Ok(Settled {
                    passes,
                    settle_steps,
                });
            };
            if passes >= self.settings.max_backlash_passes {
                return Err(PhysicsError::BacklashUnresolved {
                    joint: self.robot.movable(m).name.clone(),
                    configuration: self.configuration_text(q),
                    passes,
                });
            }
        }
    }

    /// Per movable joint, the side an unloaded link rests on: trailing the drive, −δ after a
    /// move in the positive direction, +δ after a negative one, 0 before the first move.
    fn trailing_sides(&self) -> Vec<f64> {
        self.servos
            .iter()
            .zip(&self.approach)
            .map(|(s, approach)| -s.physics.backlash * approach.sign())
            .collect()
    }

    /// The first guess of every joint's side: the load's side where the kinematic prediction
    /// clearly exceeds the friction, the trailing side where it clearly does not, else the side
    /// the load held the joint on last time (or the trailing one).
    fn first_guess_sides(&self, predicted: &[f64], trailing: &[f64]) -> Vec<f64> {
        (0..self.servos.len())
            .map(|m| {
                let p = self.servos[m].physics;
                // The kinematic prediction is good to about 1 %: trust it outside a ±2 % band.
                let load = predicted[m].abs();
                if load > 1.02 * p.friction {
                    p.backlash * predicted[m].signum()
                } else if load < 0.98 * p.friction {
                    trailing[m]
                } else {
                    self.loaded_side[m].unwrap_or(trailing[m])
                }
            })
            .collect()
    }

    /// Reads every joint's load from its settled spring at drive positions `q`, records where
    /// the load holds it, and moves `sides` to where the links should rest. Returns the first
    /// joint whose side changed, if any.
    ///
    /// A link leaves the trailing side when its load there exceeds the friction (`pushed_off`
    /// records that it did); on the load's side it then stays as long as the load keeps its
    /// direction, even where the load there is below the friction (nothing pushes it back).
    /// Without that memory a load just above the friction at the trailing side and just below
    /// it at the load's side sent the link back and forth until the passes ran out.
    fn read_sides(
        &mut self,
        q: &[f64],
        trailing: &[f64],
        sides: &mut [f64],
        pushed_off: &mut [bool],
    ) -> Option<usize> {
        let link = self.link_side();
        let mut changed = None;
        for m in 0..self.servos.len() {
            let p = self.servos[m].physics;
            if p.backlash == 0.0 {
                continue;
            }
            let rest = q[m] + self.offsets[m];
            let load = p.stiffness * (link[m] - rest);
            let loaded = load.abs() > p.friction;
            let load_side = p.backlash * load.signum();
            if loaded && sides[m] == trailing[m] {
                pushed_off[m] = true;
            }
            let held = pushed_off[m] && sides[m] == load_side;
            let side = if loaded || held {
                load_side
            } else {
                trailing[m]
            };
            self.loaded_side[m] = (loaded || held).then_some(side);
            if side != sides[m] {
                sides[m] = side;
                changed = changed.or(Some(m));
            }
        }
        changed
    }
}
