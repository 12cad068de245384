//! Adam (Kingma and Ba 2015) over named variables, with its moments open to the checkpoint:
//! candle-nn's optimizer keeps them private, and a resumed run that restarted them at zero
//! would take larger steps than the uninterrupted run and end elsewhere.
//!
//! The update is candle-nn's `AdamW` without weight decay, term for term, so a run is the same
//! with either.

use std::collections::HashMap;

use candle_core::{Tensor, Var};

/// Adam settings (the paper's defaults but the learning rate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdamParams {
    /// Learning rate.
    pub lr: f64,
    /// Decay of the first moment.
    pub beta1: f64,
    /// Decay of the second moment.
    pub beta2: f64,
    /// Added to the root of the second moment.
    pub eps: f64,
}

impl AdamParams {
    /// The paper's betas and epsilon with learning rate `lr`.
    pub fn with_lr(lr: f64) -> Self {
        Self { lr, beta1: 0.9, beta2: 0.999, eps: 1e-8 }
    }
}

struct Slot {
    name: String,
    var: Var,
    m: Tensor,
    v: Tensor,
}

/// The optimizer: a variable list, each with its two moments, and the step count.
pub struct Adam {
    slots: Vec<Slot>,
    step: u64,
    params: AdamParams,
}

impl std::fmt::Debug for Adam {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Adam")
            .field("variables", &self.slots.len())
            .field("step", &self.step)
            .field("params", &self.params)
            .finish()
    }
}

impl Adam {
    /// Fresh moments (zeros) for `vars`.
    pub fn new(vars: Vec<(String, Var)>, params: AdamParams) -> candle_core::Result<Self> {
        let slots = vars
            .into_iter()
            .map(|(name, var)| {
                let m = var.zeros_like()?;
                let v = var.zeros_like()?;
                Ok(Slot { name, var, m, v })
            })
            .collect::<candle_core::Result<_>>()?;
        Ok(Self { slots, step: 0, params })
    }

    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Back-propagates `loss` and takes one step on every variable it reaches.
    pub fn backward_step(&mut self, loss: &Tensor) -> candle_core::Result<()> {
        let grads = loss.backward()?;
        self.step += 1;
        let AdamParams { lr, beta1, beta2, eps } = self.params;
        let exponent = i32::try_from(self.step).unwrap_or(i32::MAX);
        let scale_m = 1.0 / (1.0 - beta1.powi(exponent));
        let scale_v = 1.0 / (1.0 - beta2.powi(exponent));
        for slot in &mut self.slots {
            let Some(g) = grads.get(slot.var.as_tensor()) else { continue };
            let m = ((&slot.m * beta1)? + (g * (1.0 - beta1))?)?;
            let v = ((&slot.v * beta2)? + (g.sqr()? * (1.0 - beta2))?)?;
            let m_hat = (&m * scale_m)?;
            let v_hat = (&v * scale_v)?;
            let adjusted = (m_hat / (v_hat.sqrt()? + eps)?)?;
            let theta = (slot.var.as_tensor() - (adjusted * lr)?)?;
            slot.var.set(&theta)?;
            // Detached, or each step's moments would hold the graph of every step before them
            // (about 150 MB a step at batch 100, until the machine runs out of memory).
            slot.m = m.detach();
            slot.v = v.detach();
        }
        Ok(())
    }

    /// The moments by variable name (`m.NAME`, `v.NAME`), for a checkpoint.
    pub fn moments(&self) -> candle_core::Result<HashMap<String, Tensor>> {
        let mut out = HashMap::new();
        for slot in &self.slots {
            out.insert(format!("m.{}", slot.name), slot.m.copy()?);
            out.insert(format!("v.{}", slot.name), slot.v.copy()?);
        }
        Ok(out)
    }

    /// Puts back the moments (named as [`Self::moments`] names them) and the step count a
    /// checkpoint saved; names a missing or misshapen moment.
    pub fn restore(&mut self, step: u64, moments: &HashMap<String, Tensor>) -> Result<(), String> {
        for slot in &mut self.slots {
            for (kind, target) in [("m", &mut slot.m), ("v", &mut slot.v)] {
                let key = format!("{kind}.{}", slot.name);
                let t = moments.get(&key).ok_or_else(|| format!("`{key}` is missing"))?;
                if t.dims() != slot.var.dims() {
                    return Err(format!(
                        "`{key}` has shape {:?}, the variable {:?}",
                        t.dims(),
                        slot.var.dims()
                    ));
                }
                *target = t.clone();
            }
        }
        self.step = step;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use candle_core::{DType, Device, Tensor, Var};

    use super::*;

    fn quadratic_step(adam: &mut Adam, w: &Var) {
        let target = Tensor::new(&[1.0f32, -2.0], &Device::Cpu).unwrap();
        let loss = (w.as_tensor() - &target).unwrap().sqr().unwrap().sum_all().unwrap();
        adam.backward_step(&loss).unwrap();
    }

    #[test]
    fn after_a_step_of_pilotnet_no_moment_holds_the_steps_graph() {
        use crate::model::pilotnet::{HeadKind, INPUT_HEIGHT, INPUT_WIDTH, PilotNet};
        let (varmap, net) = PilotNet::seeded(2).unwrap();
        let vars: Vec<(String, Var)> =
            varmap.data().lock().unwrap().iter().map(|(k, v)| (k.clone(), v.clone())).collect();
        let mut adam = Adam::new(vars, AdamParams::with_lr(1e-4)).unwrap();
        let x = Tensor::rand(0f32, 255.0, (2, 3, INPUT_HEIGHT, INPUT_WIDTH), &Device::Cpu).unwrap();
        let features = net.features(&x, None).unwrap();
        let pred = net.head(HeadKind::Steering).forward(&features).unwrap();
        let loss = pred.sqr().unwrap().mean_all().unwrap();
        adam.backward_step(&loss).unwrap();
        // A moment that tracked its ops would keep every earlier step's graph alive: about
        // 150 MB a step at batch 100, until the machine runs out of memory.
        for slot in &adam.slots {
            assert!(!slot.m.track_op() && !slot.v.track_op(), "{} keeps a graph", slot.name);
        }
    }

    #[test]
    fn the_update_matches_the_paper_and_moments_round_trip() {
        let w = Var::zeros(2, DType::F32, &Device::Cpu).unwrap();
        let mut adam = Adam::new(vec![("w".into(), w.clone())], AdamParams::with_lr(0.1)).unwrap();
        quadratic_step(&mut adam, &w);
        // Step 1: m_hat = g, v_hat = g^2, so each weight moves by lr * sign(g).
        let after: Vec<f32> = w.as_tensor().to_vec1().unwrap();
        assert!((after[0] - 0.1).abs() < 1e-6 && (after[1] + 0.1).abs() < 1e-6, "{after:?}");
        quadratic_step(&mut adam, &w);
        assert_eq!(adam.step_count(), 2);
        let saved = adam.moments().unwrap();
        let mut fresh = Adam::new(vec![("w".into(), w.clone())], AdamParams::with_lr(0.1)).unwrap();
        fresh.restore(2, &saved).unwrap();
        assert_eq!(
            fresh.moments().unwrap()["m.w"].to_vec1::<f32>().unwrap(),
            saved["m.w"].to_vec1::<f32>().unwrap()
        );
        assert!(fresh.restore(2, &HashMap::new()).unwrap_err().contains("`m.w` is missing"));
    }
}
