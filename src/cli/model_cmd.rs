//! `pitwall model info`, `pitwall model init`, and `pitwall sim run --model`.

use std::ops::ControlFlow;
use std::path::Path;

use anyhow::bail;

use super::ExpertArgs;
use crate::model::file::{Model, ModelMeta};
use crate::model::pilot::{ModelDriver, Policy};
use crate::model::pilotnet::{HeadKind, PilotNet};
use crate::sim::run::{RunOptions, RunReport, run};
use crate::sim::simulator::CameraRequest;

pub(super) fn info(file: &Path, json: bool) -> anyhow::Result<()> {
    let bytes = std::fs::read(file).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    let meta = crate::model::file::read_meta(file, &bytes)?;
    if json {
        println!("{}", serde_json::to_string(&meta)?);
        return Ok(());
    }
    let head = |h: &crate::model::file::HeadState| {
        if h.trained {
            let loss =
                h.val_loss.map(|l| format!(", best validation MSE {l:.5}")).unwrap_or_default();
            let s = if h.epochs == 1 { "" } else { "s" };
            format!("trained, {} epoch{s}{loss}", h.epochs)
        } else {
            "untrained".to_owned()
        }
    };
    println!(
        "model      {} (format {} v{}, pitwall {})",
        file.display(),
        meta.format,
        meta.format_version,
        meta.pitwall_version
    );
    println!("created    {}", meta.created_at);
    println!(
        "input      {}x{} from {}x{} frames, rows {}..{}, normalised {}",
        meta.input.width,
        meta.input.height,
        meta.preprocess.frame_width,
        meta.preprocess.frame_height,
        meta.preprocess.crop_top,
        meta.preprocess.crop_bottom,
        meta.input.normalisation
    );
    println!("steering   {}", head(&meta.heads.steering));
    println!(
        "throttle   {}{}",
        head(&meta.heads.throttle),
        if meta.heads.throttle.trained { "" } else { " (drives with the cruise control)" }
    );
    if let Some(t) = &meta.training {
        println!(
            "training   seed {}, batch {}, learning rate {}",
            t.seed, t.batch_size, t.learning_rate
        );
        for s in &t.sessions {
            println!("  data     {} at edit revision {} ({} frames)", s.path, s.revision, s.frames);
        }
        for (k, v) in &t.settings {
            println!("  {k:<8} {v}");
        }
    }
    Ok(())
}

pub(super) fn init(out: &Path, seed: u64) -> anyhow::Result<()> {
    let (varmap, _) = PilotNet::seeded(seed)?;
    Model::from_varmap(&varmap, ModelMeta::untrained())?.save(out)?;
    println!("wrote an untrained PilotNet (seed {seed}) to {}", out.display());
    Ok(())
}

/// Drives the run with a model from the center camera (JPEG, as every link delivers it).
pub(super) fn drive(
    path: &Path,
    args: &ExpertArgs,
    mut options: RunOptions,
) -> anyhow::Result<RunReport> {
    let model = Model::load(path)?;
    let set_speed = match args.speed {
        Some(mph) => mph,
        None if model.meta.trained(HeadKind::Throttle) => options.sim.speed_cap_mph,
        None => bail!("{} steers only: give --speed for its cruise control", path.display()),
    };
    if !model.meta.trained(HeadKind::Steering) {
        eprintln!("pitwall: warning: {} has an untrained steering head", path.display());
    }
    options.cameras = CameraRequest { jpeg: true, ..CameraRequest::CENTER_JPEG };
    let mut driver = ModelDriver::new(Policy::new(model, set_speed));
    let report = run(&options, &mut driver, |_, _| ControlFlow::Continue(()));
    if let Some(first) = driver.errors.first() {
        bail!("{} frames could not be driven (first: {first})", driver.errors.len());
    }
    Ok(report)
}
