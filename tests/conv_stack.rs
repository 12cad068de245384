//! The convolution stack (every layer of a backbone as one candle op) against the same layers
//! applied one by one with `conv2d_nhwc`: the output and the gradients of the input and of every
//! weight and bias must be equal, bit for bit, since both run the same passes on the same
//! numbers (only autograd's bookkeeping between the layers differs, and adding a gradient to
//! zeros changes no bits). `tests/conv.rs` checks the layer op itself against stock candle.

use candle_core::{Device, Tensor, Var};
use pitwall::model::conv::{InputLayout, conv2d_nhwc, conv2d_stack};

fn random(shape: &[usize], seed: u64) -> Tensor {
    let mut rng = pitwall::sim::rng::SplitMix64::new(seed);
    let count: usize = shape.iter().product();
    let values: Vec<f32> = (0..count).map(|_| rng.range(-1.0, 1.0) as f32).collect();
    Tensor::from_vec(values, shape, &Device::Cpu).unwrap()
}

fn values(t: &Tensor) -> Vec<f32> {
    t.flatten_all().unwrap().to_vec1().unwrap()
}

fn assert_same(what: &str, got: &Tensor, want: &Tensor) {
    assert_eq!(got.dims(), want.dims(), "{what}: shape");
    let (got, want) = (values(got), values(want));
    let differ = got.iter().zip(&want).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "{what}: {differ} of {} values differ", want.len());
}

/// PilotNet's backbone as (in channels, out channels, kernel, stride), at 160 x 80.
const BACKBONE: [(usize, usize, usize, usize); 5] =
    [(3, 24, 5, 2), (24, 36, 5, 2), (36, 48, 5, 2), (48, 64, 3, 1), (64, 64, 3, 1)];

/// Random weights and biases for `layers` (as [`BACKBONE`]), each with its stride, layer `i`
/// seeded from `seed + i`.
fn layer_params(layers: &[(usize, usize, usize, usize)], seed: u64) -> Vec<(Var, Var, usize)> {
    layers
        .iter()
        .zip(seed..)
        .map(|(&(c, o, k, s), seed)| {
            let weight = Var::from_tensor(&random(&[o, c, k, k], 10 * seed)).unwrap();
            let bias = Var::from_tensor(&random(&[o], 10 * seed + 1)).unwrap();
            (weight, bias, s)
        })
        .collect()
}

/// The layers as `conv2d_stack` takes them.
fn tensors(params: &[(Var, Var, usize)]) -> Vec<(&Tensor, &Tensor, usize)> {
    params.iter().map(|(w, b, s)| (w.as_tensor(), b.as_tensor(), *s)).collect()
}

/// Layers as (in channels, out channels, kernel, stride).
fn check(n: usize, (h, w): (usize, usize), layers: &[(usize, usize, usize, usize)], seed: u64) {
    for (layout, input_grad, elu) in [
        (InputLayout::Nchw, false, true),
        (InputLayout::Nhwc, true, true),
        (InputLayout::Nhwc, true, false),
    ] {
        let c = layers[0].0;
        let shape = match layout {
            InputLayout::Nchw => [n, c, h, w],
            InputLayout::Nhwc => [n, h, w, c],
        };
        let what = format!("n{n} {h}x{w} {layers:?} {layout:?} elu {elu}");
        let x = Var::from_tensor(&random(&shape, seed)).unwrap();
        let params = layer_params(layers, seed + 1);
        let refs = tensors(&params);
        let stacked = conv2d_stack(&x, &refs, layout, input_grad, elu).unwrap();
        let mut one_by_one = x.as_tensor().clone();
        for (i, (weight, bias, stride)) in refs.iter().enumerate() {
            let (layout, grad) =
                if i == 0 { (layout, input_grad) } else { (InputLayout::Nhwc, true) };
            one_by_one =
                conv2d_nhwc(&one_by_one, weight, bias, *stride, layout, grad, elu).unwrap();
        }
        assert_same(&format!("{what}: output"), &stacked, &one_by_one);
        // A loss whose gradient at the output is a random tensor, so every output counts.
        let r = random(stacked.dims(), seed + 99);
        let grads = |y: &Tensor| (y * &r).unwrap().sum_all().unwrap().backward().unwrap();
        let (g_stacked, g_layers) = (grads(&stacked), grads(&one_by_one));
        for (i, (weight, bias, _)) in params.iter().enumerate() {
            for (name, var) in [("weight", weight), ("bias", bias)] {
                let (got, want) = (g_stacked.get(var), g_layers.get(var));
                assert_same(
                    &format!("{what}: layer {i} {name} gradient"),
                    got.unwrap(),
                    want.unwrap(),
                );
            }
        }
        match (g_stacked.get(&x), g_layers.get(&x)) {
            (Some(got), Some(want)) => assert_same(&format!("{what}: input gradient"), got, want),
            (None, None) => assert!(!input_grad, "{what}: no input gradient"),
            _ => panic!("{what}: the input gradient is computed by one and not the other"),
        }
    }
}

#[test]
fn the_pilotnet_backbone_as_one_op_matches_its_layers_one_by_one() {
    check(2, (80, 160), &BACKBONE, 1);
}

#[test]
fn odd_stacks_match_their_layers_one_by_one() {
    check(3, (23, 31), &[(3, 5, 3, 2), (5, 7, 3, 1), (7, 4, 2, 1)], 2);
    check(1, (9, 9), &[(2, 3, 1, 2)], 3);
    check(5, (17, 13), &[(4, 36, 3, 1), (36, 9, 2, 2)], 4);
}

#[test]
fn a_stack_checks_its_parameters_and_shapes() {
    let x = random(&[1, 3, 10, 10], 1);
    let (w, b) = (random(&[4, 3, 3, 3], 2), random(&[4], 3));
    let wrong = random(&[4, 2, 3, 3], 4);
    let err = conv2d_stack(&x, &[(&w, &b, 1), (&wrong, &b, 1)], InputLayout::Nchw, false, true)
        .unwrap_err()
        .to_string();
    assert!(err.contains("does not fit"), "{err}");
    let short = random(&[3], 5);
    let err = conv2d_stack(&x, &[(&w, &short, 1)], InputLayout::Nchw, false, true)
        .unwrap_err()
        .to_string();
    assert!(err.contains("layer 0: bias [3]"), "{err}");
    let err = conv2d_stack(&x, &[], InputLayout::Nchw, false, true).unwrap_err().to_string();
    assert!(err.contains("no layers"), "{err}");
    // Inference (no variables): the same output, nothing kept for a backward pass.
    let y = conv2d_stack(&x, &[(&w, &b, 1)], InputLayout::Nchw, false, true).unwrap();
    let want = conv2d_nhwc(&x, &w, &b, 1, InputLayout::Nchw, false, true).unwrap();
    assert_same("inference", &y, &want);
    // An input that takes part in a graph, with no input gradient asked for and fixed weights:
    // autograd still runs the backward pass, which must not fail.
    let x_var = Var::from_tensor(&x).unwrap();
    let (w2, b2) = (random(&[2, 4, 3, 3], 6), random(&[2], 7));
    let two = [(&w, &b, 1), (&w2, &b2, 1)];
    let y = conv2d_stack(&x_var, &two, InputLayout::Nchw, false, true).unwrap();
    let grads = y.sum_all().unwrap().backward().unwrap();
    assert!(grads.get(&x_var).is_none(), "no input gradient asked for, none computed");
}

/// The backbone's output and every gradient at batch `n`, named, on the threads the caller
/// offers.
fn backbone_pass(n: usize) -> Vec<(String, Tensor)> {
    let x = Var::from_tensor(&random(&[n, 80, 160, 3], 5)).unwrap();
    let params = layer_params(&BACKBONE, 1);
    let y = conv2d_stack(&x, &tensors(&params), InputLayout::Nhwc, true, true).unwrap();
    let r = random(y.dims(), 6);
    let grads = (&y * &r).unwrap().sum_all().unwrap().backward().unwrap();
    let mut out = vec![("input gradient".to_owned(), grads.get(&x).unwrap().clone())];
    for (i, (weight, bias, _)) in params.iter().enumerate() {
        out.push((format!("layer {i} weight gradient"), grads.get(weight).unwrap().clone()));
        out.push((format!("layer {i} bias gradient"), grads.get(bias).unwrap().clone()));
    }
    out.insert(0, ("output".to_owned(), y));
    out
}

#[test]
fn a_pass_cut_into_many_tasks_on_the_pool_gives_the_bits_of_one_thread() {
    // On a pool thread each pass is cut into several runs per thread, taken by whichever
    // thread is free; the weight gradient's parts are fixed by the positions alone. At batch 8
    // most passes are cut (the first layer's forward pass into 20 runs, its weight gradient
    // into 16).
    let one = pitwall::threads::with_cores(1, || backbone_pass(8));
    let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
    let tasks = pool.install(|| pitwall::threads::with_cores(3, || backbone_pass(8)));
    assert_eq!(tasks.len(), one.len());
    for ((what, got), (_, want)) in tasks.iter().zip(&one) {
        assert_same(what, got, want);
    }
}
