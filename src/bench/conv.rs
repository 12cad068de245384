//! `pitwall bench --conv`: the backbone's convolutions at batch 100 (each with its bias and
//! ELU), pitwall's fused op against candle's stock `conv2d` + bias + ELU in the same process,
//! layer by layer (forward, and backward: every gradient of the layer) with the GFLOP/s each
//! reaches, and the whole network (one frame, batch 100, a training step) with each
//! convolution. Layers after the first read NHWC, as in the network. `--no-stock` leaves
//! candle's convolution out (a minute of the run), `--net-only` the per-layer table.

use std::time::Instant;

use candle_core::{Device, Tensor, Var};

use crate::model::conv::{self, InputLayout, conv2d_nhwc, simd_name};
use crate::model::pilotnet::{
    ConvImpl, HeadKind, INPUT_HEIGHT, INPUT_WIDTH, PilotNet, dropout_mask,
};
use crate::sim::rng::SplitMix64;
use crate::train::adam::{Adam, AdamParams};

/// One layer's numbers, milliseconds at batch 100 (medians).
#[derive(Debug, Clone, serde::Serialize)]
pub struct LayerBench {
    /// conv1..conv5.
    pub layer: String,
    /// Forward, pitwall's op.
    pub fwd_ms: f64,
    /// Backward (input and weight gradients), pitwall's op, through autograd from a loss
    /// `sum(y · r)`, less that loss's own forward and backward timed alone.
    pub bwd_ms: f64,
    /// The weight and bias gradients alone.
    pub dw_ms: f64,
    /// The input gradient alone (absent for conv1, whose input needs none).
    pub dx_ms: Option<f64>,
    /// Forward, candle's conv2d (absent with `--no-stock`).
    pub fwd_ms_stock: Option<f64>,
    /// Backward, candle's conv2d.
    pub bwd_ms_stock: Option<f64>,
    /// Forward GFLOP/s of pitwall's op (2 flops per multiply-add).
    pub fwd_gflops: f64,
    /// Backward GFLOP/s of pitwall's op (the weight gradient, and the input's but for conv1).
    pub bwd_gflops: f64,
}

/// The whole network with each convolution.
#[derive(Debug, Clone, serde::Serialize)]
pub struct NetBench {
    /// Median one-frame forward, ms.
    pub infer_1_ms_p50: f64,
    /// Batch-100 forward images per second.
    pub infer_100_images_per_s: f64,
    /// Training samples per second: batch 100, forward, backward and an Adam step.
    pub train_samples_per_s: f64,
    /// GFLOP/s of the batch-100 forward pass (PilotNet: 27.8 million multiply-adds a frame).
    pub infer_100_gflops: f64,
    /// GFLOP/s of the training step, counting it as three forward passes (as PyTorch's
    /// reference script does).
    pub train_gflops: f64,
}

/// `pitwall bench --conv`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ConvBench {
    /// Threads the machine offers (the op splits the work over them).
    pub threads: usize,
    /// The micro-kernels this CPU runs: "avx2+fma" or "portable".
    pub kernel: &'static str,
    /// Per layer.
    pub layers: Vec<LayerBench>,
    /// The network with pitwall's op.
    pub fast: NetBench,
    /// The network with candle's conv2d (absent with `--no-stock`).
    pub stock: Option<NetBench>,
}

/// Multiply-adds of one PilotNet forward pass at 160 x 80 (the reference script's `MACS`).
const NET_MACS: f64 = 27_828_806.0;

/// (C, H, W, O, K, stride) of conv1..conv5 at PilotNet's input size.
const LAYERS: [(usize, usize, usize, usize, usize, usize); 5] = [
    (3, 80, 160, 24, 5, 2),
    (24, 38, 78, 36, 5, 2),
    (36, 17, 37, 48, 5, 2),
    (48, 7, 17, 64, 3, 1),
    (64, 5, 15, 64, 3, 1),
];

fn random(shape: &[usize], seed: u64) -> candle_core::Result<Tensor> {
    let mut rng = SplitMix64::new(seed);
    let values: Vec<f32> =
        (0..shape.iter().product()).map(|_| rng.range(-1.0, 1.0) as f32).collect();
    Tensor::from_vec(values, shape, &Device::Cpu)
}

/// Median seconds of `runs` calls of `f` after one warm-up call.
fn time(runs: usize, mut f: impl FnMut() -> candle_core::Result<()>) -> candle_core::Result<f64> {
    f()?;
    let mut times = Vec::with_capacity(runs);
    for _ in 0..runs {
        let t = Instant::now();
        f()?;
        times.push(t.elapsed().as_secs_f64());
    }
    Ok(super::median(&mut times))
}

/// Milliseconds of the timing loss `sum(y · r)` alone, forward and backward, on a variable
/// shaped as a layer's output `y`: what the autograd pass spends on the loss rather than on the
/// layer.
fn loss_ms(y: &Tensor, r: &Tensor) -> candle_core::Result<f64> {
    let out = Var::from_tensor(&y.detach())?;
    Ok(time(7, || out.mul(r)?.sum_all()?.backward().map(drop))? * 1e3)
}

fn layer(
    i: usize,
    (c, h, w, o, k, s): (usize, usize, usize, usize, usize, usize),
    with_stock: bool,
) -> candle_core::Result<LayerBench> {
    let n = 100;
    let x = Var::from_tensor(&random(&[n, c, h, w], 1)?)?;
    let weight = Var::from_tensor(&random(&[o, c, k, k], 2)?)?;
    let bias = Var::from_tensor(&random(&[o], 3)?)?;
    let input_grad = i > 0;
    let (layout, x_fast) = if i == 0 {
        (InputLayout::Nchw, x.as_tensor().clone())
    } else {
        (
            InputLayout::Nhwc,
            Var::from_tensor(&x.permute((0, 2, 3, 1))?.contiguous()?)?.as_tensor().clone(),
        )
    };
    let fast = || conv2d_nhwc(&x_fast, &weight, &bias, s, layout, input_grad, true);
    let stock = |x: &Tensor| {
        x.conv2d(&weight, 0, s, 1, 1)?.broadcast_add(&bias.reshape((1, o, 1, 1))?)?.elu(1.0)
    };
    let fwd_ms = time(7, || fast().map(drop))? * 1e3;
    let y = fast()?;
    let r = random(y.dims(), 4)?;
    let bwd_ms = time(7, || fast()?.mul(&r)?.sum_all()?.backward().map(drop))? * 1e3
        - fwd_ms
        - loss_ms(&y, &r)?;
    let g = r.contiguous()?;
    let dw_ms =
        time(7, || conv::weight_grad(&x_fast, &g, weight.dims4()?, s, layout).map(drop))? * 1e3;
    let dx_ms = if input_grad {
        let dims = x_fast.dims4()?;
        Some(time(7, || conv::input_grad(&g, &weight, dims, s, layout).map(drop))? * 1e3)
    } else {
        None
    };
    let (mut fwd_ms_stock, mut bwd_ms_stock) = (None, None);
    if with_stock {
        let fwd = time(3, || stock(&x).map(drop))? * 1e3;
        let r = r.permute((0, 3, 1, 2))?.contiguous()?;
        let loss = loss_ms(&stock(&x)?, &r)?;
        let bwd =
            time(3, || stock(&x)?.mul(&r)?.sum_all()?.backward().map(drop))? * 1e3 - fwd - loss;
        (fwd_ms_stock, bwd_ms_stock) = (Some(fwd), Some(bwd));
    }
    let (oh, ow) = ((h - k) / s + 1, (w - k) / s + 1);
    let flops = 2.0 * (n * o * c * k * k * oh * ow) as f64;
    let bwd_flops = if input_grad { 2.0 * flops } else { flops };
    Ok(LayerBench {
        layer: format!("conv{}", i + 1),
        fwd_ms,
        bwd_ms,
        dw_ms,
        dx_ms,
        fwd_ms_stock,
        bwd_ms_stock,
        fwd_gflops: flops / (fwd_ms / 1e3) / 1e9,
        bwd_gflops: bwd_flops / (bwd_ms / 1e3) / 1e9,
    })
}

fn net(conv: ConvImpl) -> candle_core::Result<NetBench> {
    let (varmap, net) = PilotNet::seeded(1)?;
    let net = net.with_conv(conv);
    // Inference as a loaded model runs: weights that take no gradient.
    let frozen = crate::model::Model::from_varmap(&varmap, crate::model::ModelMeta::untrained())
        .map_err(|e| candle_core::Error::Msg(e.to_string()))?
        .net
        .with_conv(conv);
    let frame = random(&[1, 3, INPUT_HEIGHT, INPUT_WIDTH], 5)?.affine(127.5, 127.5)?;
    let batch = random(&[100, 3, INPUT_HEIGHT, INPUT_WIDTH], 6)?.affine(127.5, 127.5)?;
    let infer_1 = time(200, || frozen.forward(&frame, false).map(drop))?;
    let infer_100 = time(7, || frozen.forward(&batch, false).map(drop))?;
    let mut vars: Vec<(String, Var)> = varmap
        .data()
        .lock()
        .map_err(|_| candle_core::Error::Msg("varmap lock".into()))?
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    vars.sort_by(|a, b| a.0.cmp(&b.0));
    let mut adam = Adam::new(vars, AdamParams::with_lr(1e-4))?;
    let mut rng = SplitMix64::new(7);
    let target = Tensor::zeros(100, candle_core::DType::F32, &Device::Cpu)?;
    // 20 steps, as the PyTorch reference times, on a pool thread as the trainer runs them.
    let step = crate::threads::on_pool(|| {
        time(20, || {
            let mask = dropout_mask(100, &mut rng)?;
            let features = net.features(&batch, Some(&mask))?;
            let pred = net.head(HeadKind::Steering).forward(&features)?;
            adam.backward_step(&candle_nn::loss::mse(&pred, &target)?)
        })
    })?;
    Ok(NetBench {
        infer_1_ms_p50: infer_1 * 1e3,
        infer_100_images_per_s: 100.0 / infer_100,
        train_samples_per_s: 100.0 / step,
        infer_100_gflops: 100.0 * 2.0 * NET_MACS / infer_100 / 1e9,
        train_gflops: 100.0 * 6.0 * NET_MACS / step / 1e9,
    })
}

/// Runs it (about a minute with the stock convolution, most of it in the stock convolution);
/// without `with_layers`, only the whole network.
pub fn run(with_stock: bool, with_layers: bool) -> candle_core::Result<ConvBench> {
    let layers = if with_layers {
        LAYERS
            .iter()
            .enumerate()
            .map(|(i, l)| layer(i, *l, with_stock))
            .collect::<Result<_, _>>()?
    } else {
        Vec::new()
    };
    Ok(ConvBench {
        threads: crate::threads::cores(),
        kernel: simd_name(),
        layers,
        fast: net(ConvImpl::Fast)?,
        stock: if with_stock { Some(net(ConvImpl::Stock)?) } else { None },
    })
}

impl ConvBench {
    /// A human-readable table.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut out = String::new();
        if self.layers.is_empty() {
            let _ = writeln!(out, "({} threads, {})", self.threads, self.kernel);
        } else {
            let _ = writeln!(
                out,
                "{:<6} {:>8} {:>8} {:>8} {:>8} {:>10} {:>10} {:>8} {:>8}   (batch 100, ms; {} threads, {})",
                "layer",
                "fwd",
                "bwd",
                "dW",
                "dx",
                "fwd stock",
                "bwd stock",
                "fwd GF/s",
                "bwd GF/s",
                self.threads,
                self.kernel
            );
        }
        let ms = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |v| format!("{v:.2}"));
        for l in &self.layers {
            let _ = writeln!(
                out,
                "{:<6} {:>8.2} {:>8.2} {:>8.2} {:>8} {:>10} {:>10} {:>8.1} {:>8.1}",
                l.layer,
                l.fwd_ms,
                l.bwd_ms,
                l.dw_ms,
                ms(l.dx_ms),
                ms(l.fwd_ms_stock),
                ms(l.bwd_ms_stock),
                l.fwd_gflops,
                l.bwd_gflops
            );
        }
        for (name, n) in [("pitwall", Some(&self.fast)), ("stock", self.stock.as_ref())] {
            let Some(n) = n else { continue };
            let _ = writeln!(
                out,
                "{name:<8} infer_1 {:.3} ms p50, infer_100 {:.0} images/s ({:.1} GFLOP/s), \
                 train {:.1} samples/s ({:.1} GFLOP/s)",
                n.infer_1_ms_p50,
                n.infer_100_images_per_s,
                n.infer_100_gflops,
                n.train_samples_per_s,
                n.train_gflops
            );
        }
        out
    }
}
