//! Running a scenario with your own identifier, from library code: implement
//! `rig::identify::identifier::Identifier` (the nominal robot and a measurement set in, the
//! identified model out), add it to the scenario's methods, and run. The rig puts it through the
//! same physics, camera, trials and scores as its own methods.
//!
//!     cargo run --release --example custom_identifier -- scenarios/noisy.toml
//!
//! This identifier starts from Method-I and refines it with the rig's maximum likelihood: the
//! same figures as the built-in `refined` method. Put your own in `identify`.

use std::sync::Arc;

use rig::experiment::runner::{RunOptions, run};
use rig::experiment::scenario::{MethodSpec, load};
use rig::identify::Identification;
use rig::identify::identifier::{Identified, Identifier, IdentifierError};
use rig::measure::measurement::MeasurementSet;
use rig::model::robot::Robot;

/// An identifier must be `Send + Sync` (trials run in parallel) and give the same model for the
/// same data (results must not depend on the thread count).
#[derive(Debug)]
struct MyIdentifier;

impl Identifier for MyIdentifier {
    fn name(&self) -> &str {
        "mine"
    }

    fn identify(
        &self,
        nominal: &Robot,
        data: &MeasurementSet,
    ) -> Result<Identified, IdentifierError> {
        let start = rig::identify::point_method(nominal, data)?;
        let (model, report) = rig::identify::refine::refine(nominal, data, &start.model)?;
        Ok(Identified {
            identification: Identification {
                model,
                fits: start.fits,
                compensation: None,
                held: Vec::new(),
            },
            refine: Some(report),
        })
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenarios/noisy.toml".to_string());
    let mut set = load(std::path::Path::new(&path))?;
    for point in &mut set.points {
        point
            .methods
            .push(MethodSpec::Custom(Arc::new(MyIdentifier)));
    }
    let result = run(
        &set,
        RunOptions {
            threads: None,
            ..Default::default()
        },
    )?;
    print!(
        "{}",
        rig::report::tables(&rig::report::summarize(&set, &result))
    );
    Ok(())
}
