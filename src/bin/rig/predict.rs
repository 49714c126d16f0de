//! `rig predict`: a saved model ([`rig::report::predict::SavedModel`]) applied to a measurement
//! file's configurations, its prediction against the measured points printed and, with
//! `--out`, written.

use anyhow::{Result, bail};

use crate::args::PredictArgs;
use rig::measure::measurement::{MeasurementSet, ReadOptions};
use rig::report::output::Outputs;
use rig::score;

pub fn run(args: &PredictArgs) -> Result<String> {
    let (saved, couplings) =
        crate::load::saved_model(&args.model, &args.data, args.out.as_deref())?;
    let nominal = &saved.nominal;
    let options = ReadOptions {
        couplings,
        ..ReadOptions::default()
    };
    let data = MeasurementSet::read_csv_with(&args.data, nominal, &options)?;
    let id = &saved.identification;
    let predicted = predicted(args, nominal, id, &data)?;
    let model = &id.model;
    let test = score::against_test_points_with(model, nominal, &data, |i, _| predicted[i].clone());
    let rows = score::row_residuals(model, nominal, &data, &predicted);
    let mut text = format!(
        "rig predict: robot '{}', {} method's model from {}{}\ndata: {}: {} samples\n\n",
        nominal.name(),
        saved.method,
        args.model.display(),
        match saved.couplings.is_empty() {
            true => String::new(),
            false => format!(", couplings {}", saved.couplings.join("; ")),
        },
        args.data.display(),
        data.samples.len()
    );
    if let Some(s) = rig::report::residuals::summary(&rows) {
        text.push_str(
            &rig::report::residuals::text(&s, false)
                .replace("fit residuals:", "calibration rows against the prediction:"),
        );
    }
    match &test {
        Some(t) => text.push_str(&rig::report::identify::point_score(t)),
        None => text.push_str("no test rows\n\n"),
    }
    if let Some(out) = &args.out {
        let csv = rig::report::predict::predicted_csv(nominal, model, &data, &predicted)?;
        let mut files = Outputs::new();
        files.add(out, csv.as_bytes())?;
        files.commit()?;
        text.push_str(&format!("wrote {}\n", out.display()));
    }
    Ok(text)
}

/// Every sample's predicted points, or why the model cannot predict them: a row whose end the
/// model does not predict is refused naming its line.
fn predicted(
    args: &PredictArgs,
    nominal: &rig::model::robot::Robot,
    id: &rig::identify::Identification,
    data: &MeasurementSet,
) -> Result<Vec<Vec<nalgebra::Point3<f64>>>> {
    if let Some((p, name)) = (data.samples.iter().flat_map(|s| &s.points))
        .map(|p| (p, &nominal.link(p.end).name))
        .find(|(_, name)| id.model.end_index(name).is_none())
    {
        let ends: Vec<&str> = id.model.ends.iter().map(|e| e.name.as_str()).collect();
        bail!(
            "{} line {}: end '{name}' is not one the model predicts (its ends: {})",
            args.data.display(),
            p.line,
            ends.join(", ")
        );
    }
    let predicted = match (
        score::identification_points(id, nominal, data),
        &id.compensation,
    ) {
        (Some(p), _) => p,
        (None, Some(c)) => {
            let why = c.predict(&id.model, nominal, data).err();
            bail!(
                "{}: the compensated model cannot predict these configurations: {}",
                args.data.display(),
                why.map_or("a held joint moves".to_string(), |e| e.to_string())
            );
        }
        (None, None) => bail!(
            "{}: the model cannot predict these configurations (a sample has another robot's joints)",
            args.data.display()
        ),
    };
    Ok(predicted)
}
