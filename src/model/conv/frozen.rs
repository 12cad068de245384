//! Convolutions whose weights never change (a loaded model driving), with the weights packed
//! once instead of on every call.
//!
//! [`super::Conv2dOp`] packs a layer's weights into the kernel's panels on every forward pass,
//! because in training they change every step. A model that drives reads the same weights for
//! every frame, so [`FrozenConv`] packs them when it is made and the forward pass only runs
//! the kernels: the same panels, so the same numbers, bit for bit. It keeps the tap offsets of
//! the first input size it sees as well (they depend on the input's height and width).

use std::sync::{Arc, OnceLock};

use candle_core::{CpuStorage, CustomOp1, Layout, Result, Shape, Tensor};

use super::forward::{Panel, forward_packed, pack_panels};
use super::geometry::{Dims, InputLayout};
use super::kernel::Offsets;
use super::slice;

/// One convolution with its bias (and ELU when asked), weights packed.
#[derive(Debug, Clone)]
pub struct FrozenConv {
    /// (O, C, K, K).
    weight_dims: (usize, usize, usize, usize),
    stride: usize,
    layout: InputLayout,
    elu: bool,
    panels: Arc<Vec<Panel>>,
    /// The tap offsets for the first input's (height, width); another size computes its own.
    taps: Arc<OnceLock<((usize, usize), Offsets)>>,
}

impl FrozenConv {
    /// Packs `weight (O, C, K, K)` and `bias (O)` for inputs stored as `layout`.
    pub fn new(
        weight: &Tensor,
        bias: &Tensor,
        stride: usize,
        layout: InputLayout,
        elu: bool,
    ) -> Result<Self> {
        let weight_dims = weight.dims4()?;
        let (o, c, k, _) = weight_dims;
        if bias.dims() != [o] {
            candle_core::bail!("conv2d: bias {:?} for {o} output channels", bias.dims());
        }
        // The packing reads only the weight's sizes and the layout: any input that fits will do.
        let probe = match layout {
            InputLayout::Nchw => [1, c, k, k],
            InputLayout::Nhwc => [1, k, k, c],
        };
        let d = Dims::of(&probe, weight.dims(), stride, layout)?;
        let w = weight.flatten_all()?.to_vec1::<f32>()?;
        let b = bias.to_vec1::<f32>()?;
        let panels = Arc::new(pack_panels(&w, &b, &d));
        Ok(Self { weight_dims, stride, layout, elu, panels, taps: Arc::default() })
    }

    /// `x` through the layer, as an (N, OH, OW, O) tensor (no gradient).
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        x.contiguous()?.apply_op1_no_bwd(self)
    }
}

impl CustomOp1 for FrozenConv {
    fn name(&self) -> &'static str {
        "pitwall-conv2d-frozen"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let (o, c, k, k2) = self.weight_dims;
        let d = Dims::of(layout.dims(), &[o, c, k, k2], self.stride, self.layout)?;
        let size = (d.h, d.w);
        let (first, kept) = self.taps.get_or_init(|| (size, Offsets::new(d.tap_offsets())));
        let other;
        let taps = if *first == size {
            kept
        } else {
            other = Offsets::new(d.tap_offsets());
            &other
        };
        let y = forward_packed(slice(storage, layout)?, (&self.panels, taps), self.elu, &d);
        Ok((CpuStorage::F32(y), Shape::from((d.n, d.oh, d.ow, d.o))))
    }
}
