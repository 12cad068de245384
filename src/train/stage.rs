//! One stage of a run: epochs of shuffled, augmented Adam steps on one head, validation after
//! each, the best epoch's weights kept, and a checkpoint written at every epoch's end.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use candle_core::Tensor;
use candle_nn::VarMap;

use super::adam::{Adam, AdamParams};
use super::checkpoint::{Checkpoint, Fingerprint, Position};
use super::dataset::{Dataset, Sample};
use super::report::{EpochReport, StageReport, TrainEvent};
use super::trainer::{TrainConfig, vars_of};
use crate::model::file::ModelError;
use crate::model::pilotnet::{HeadKind, PilotNet, dropout_mask};
use crate::model::preprocess::batch_tensor;
use crate::sim::rng::SplitMix64;

fn label(s: &Sample, head: HeadKind) -> f32 {
    match head {
        HeadKind::Steering => s.steering,
        HeadKind::Throttle => s.throttle,
    }
}

/// Named weights of a head (and the backbone, for steering), in the varmap's order.
pub(super) type Weights = Vec<(String, Tensor)>;

/// What every stage of one run shares.
pub(super) struct StageRun<'a> {
    pub(super) varmap: &'a VarMap,
    pub(super) net: &'a PilotNet,
    pub(super) data: &'a Dataset,
    pub(super) config: &'a TrainConfig,
    pub(super) fingerprint: Fingerprint,
    /// From a resumed checkpoint, for its stage only: Adam's moments and the best weights.
    pub(super) moments: Option<(HashMap<String, Tensor>, HashMap<String, Tensor>)>,
}

impl StageRun<'_> {
    /// Writes the checkpoint, when the run keeps one.
    pub(super) fn save(
        &self,
        position: &Position,
        adam: Option<&Adam>,
        best: Option<&[(String, Tensor)]>,
    ) -> Result<(), ModelError> {
        let Some(path) = &self.config.checkpoint else { return Ok(()) };
        let mut tensors = HashMap::new();
        let all = self.varmap.data().lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        for (name, var) in all.iter() {
            tensors.insert(format!("w.{name}"), var.as_tensor().copy()?);
        }
        drop(all);
        if let Some(adam) = adam {
            tensors.extend(adam.moments()?.into_iter().map(|(k, t)| (format!("adam.{k}"), t)));
        }
        for (name, t) in best.unwrap_or_default() {
            tensors.insert(format!("best.{name}"), t.clone());
        }
        Checkpoint { fingerprint: self.fingerprint.clone(), position: position.clone(), tensors }
            .save(path)
    }

    pub(super) fn stage(
        &mut self,
        head: HeadKind,
        position: &mut Position,
        cancel: &AtomicBool,
        snapshot_last: bool,
        progress: &mut impl FnMut(TrainEvent),
    ) -> Result<(StageReport, Option<Weights>), ModelError> {
        let (data, config, net) = (self.data, self.config, self.net);
        let vars = vars_of(self.varmap, head);
        let mut adam = Adam::new(vars.clone(), AdamParams::with_lr(config.lr))?;
        let stage_seed = config.seed ^ if head == HeadKind::Steering { 0x5157 } else { 0x7407 };
        let mut rng = SplitMix64::new(stage_seed);
        let mut report = StageReport {
            head,
            epochs: Vec::new(),
            best_epoch: 0,
            best_loss: f64::INFINITY,
            baseline_val_loss: baseline(data, head),
        };
        let mut best: Option<Vec<(String, Tensor)>> = None;
        // A checkpoint from a stage's start has no moments: that stage starts fresh.
        if let Some((moments, best_weights)) = self.moments.take()
            && position.current.is_some()
        {
            let bad = |problem: String| ModelError::Invalid {
                path: config.checkpoint.clone().unwrap_or_default(),
                problem,
            };
            adam.restore(position.adam_step, &moments).map_err(bad)?;
            rng = SplitMix64::from_state(position.rng_state);
            if let Some(current) = position.current.clone() {
                report = current;
            }
            if !best_weights.is_empty() {
                let restored = vars
                    .iter()
                    .map(|(name, _)| {
                        best_weights
                            .get(name)
                            .map(|t| (name.clone(), t.clone()))
                            .ok_or_else(|| bad(format!("`best.{name}` is missing")))
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                best = Some(restored);
            }
        }
        progress(TrainEvent::StageStarted { head, baseline_val_loss: report.baseline_val_loss });
        let batch = config.batch.max(1);
        let batches = data.train.len().div_ceil(batch);
        'epochs: for epoch in position.next_epoch..=config.epochs {
            let started = Instant::now();
            let mut order: Vec<usize> = (0..data.train.len()).collect();
            for i in (1..order.len()).rev() {
                order.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
            }
            let (mut loss_sum, mut seen) = (0.0, 0usize);
            for (b, chunk) in order.chunks(batch).enumerate() {
                if cancel.load(Ordering::SeqCst) {
                    break 'epochs;
                }
                let loss = step(net, head, data, chunk, config, &mut rng, &mut adam)?;
                loss_sum += loss * chunk.len() as f64;
                seen += chunk.len();
                progress(TrainEvent::Batch { head, epoch, batch: b + 1, batches, loss });
            }
            let train_loss = loss_sum / seen.max(1) as f64;
            let samples_per_s = seen as f64 / started.elapsed().as_secs_f64().max(1e-9);
            let val_loss = validate(net, head, &data.val, batch)?;
            let score = val_loss.unwrap_or(train_loss);
            let is_best = score < report.best_loss;
            if is_best {
                report.best_loss = score;
                report.best_epoch = epoch;
                best = Some(
                    vars.iter()
                        .map(|(n, v)| Ok((n.clone(), v.as_tensor().copy()?)))
                        .collect::<candle_core::Result<_>>()?,
                );
            }
            let e = EpochReport { head, epoch, train_loss, val_loss, samples_per_s, best: is_best };
            report.epochs.push(e.clone());
            position.next_epoch = epoch + 1;
            position.adam_step = adam.step_count();
            position.rng_state = rng.state();
            position.current = Some(report.clone());
            self.save(position, Some(&adam), best.as_deref())?;
            progress(TrainEvent::Epoch(e));
        }
        let last = if snapshot_last {
            Some(
                vars.iter()
                    .map(|(n, v)| Ok((n.clone(), v.as_tensor().copy()?)))
                    .collect::<candle_core::Result<Weights>>()?,
            )
        } else {
            None
        };
        if let Some(best) = best {
            for ((_, var), (_, t)) in vars.iter().zip(best) {
                var.set(&t)?;
            }
        }
        Ok((report, last))
    }
}

/// One Adam step on the samples `chunk` of the training set; returns the batch's loss.
fn step(
    net: &PilotNet,
    head: HeadKind,
    data: &Dataset,
    chunk: &[usize],
    config: &TrainConfig,
    rng: &mut SplitMix64,
    adam: &mut Adam,
) -> Result<f64, ModelError> {
    let mut inputs = Vec::with_capacity(chunk.len());
    let mut targets = Vec::with_capacity(chunk.len());
    for &i in chunk {
        let s = &data.train[i];
        let (input, steering) = config.augment.apply(&s.input, s.steering, rng);
        inputs.push(input);
        targets.push(match head {
            HeadKind::Steering => steering,
            HeadKind::Throttle => s.throttle,
        });
    }
    let x = batch_tensor(&inputs)?;
    let mask = dropout_mask(chunk.len(), rng)?;
    let features = match head {
        HeadKind::Steering => net.features(&x, Some(&mask))?,
        // Frozen: no graph through the backbone, so no gradient reaches it.
        HeadKind::Throttle => net.features(&x, None)?.detach().mul(&mask)?,
    };
    let pred = net.head(head).forward(&features)?;
    let target = Tensor::from_vec(targets, chunk.len(), &crate::model::device())?;
    let loss = candle_nn::loss::mse(&pred, &target)?;
    adam.backward_step(&loss)?;
    Ok(f64::from(loss.to_scalar::<f32>()?))
}

/// Validation loss of always predicting the training labels' mean.
fn baseline(data: &Dataset, head: HeadKind) -> Option<f64> {
    let mean = data.train.iter().map(|s| f64::from(label(s, head))).sum::<f64>()
        / data.train.len().max(1) as f64;
    (!data.val.is_empty()).then(|| {
        data.val.iter().map(|s| (f64::from(label(s, head)) - mean).powi(2)).sum::<f64>()
            / data.val.len() as f64
    })
}

fn validate(
    net: &PilotNet,
    head: HeadKind,
    val: &[Sample],
    batch: usize,
) -> Result<Option<f64>, ModelError> {
    if val.is_empty() {
        return Ok(None);
    }
    let mut sum = 0.0;
    for chunk in val.chunks(batch) {
        let x = batch_tensor(chunk.iter().map(|s| &s.input))?;
        let f = net.features(&x, None)?;
        let pred: Vec<f32> = net.head(head).forward(&f)?.to_vec1()?;
        sum += pred
            .iter()
            .zip(chunk)
            .map(|(p, s)| (f64::from(*p) - f64::from(label(s, head))).powi(2))
            .sum::<f64>();
    }
    Ok(Some(sum / val.len() as f64))
}
