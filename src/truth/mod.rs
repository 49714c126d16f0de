//! Stage 1, the truth: what makes the simulated robot differ from its drawings, known only to
//! the rig.
//!
//! * [`perturb`]: the seeded geometric perturbation of the nominal robot into the true one.
//! * [`nongeometric`]: servo stiffness, backlash, friction, link compliance and gravity, the
//!   non-geometric error the physics applies.
//! * [`random`]: the seeded random streams every draw in the rig comes from.

pub mod nongeometric;
pub mod perturb;
pub mod random;
