//! pitwall's convolution (with its bias, and with and without the fused ELU) against candle's
//! stock `conv2d` + bias + ELU and against finite differences: the output and the gradients of
//! the input, weight and bias, for every PilotNet layer shape, odd sizes, strides 1, 2 and 3,
//! batch 1, odd batches (uneven splits across threads) and batch 100, reading the input in
//! NCHW (the network's first layer) and in NHWC (every later layer).
//!
//! Tolerance: the largest difference is at most 1e-4 of the largest magnitude of the stock
//! result (both sum the same products in a different order in f32); finite differences (f32,
//! step 1e-2 on a quadratic loss) agree to 2 %.

use candle_core::{DType, Device, Tensor, Var};
use pitwall::model::conv::{InputLayout, KERNELS_VAR, conv2d, conv2d_nhwc, simd_name};

struct Case {
    n: usize,
    c: usize,
    h: usize,
    w: usize,
    o: usize,
    k: usize,
    s: usize,
}

fn random(shape: &[usize], seed: u64) -> Tensor {
    let mut rng = pitwall::sim::rng::SplitMix64::new(seed);
    let count: usize = shape.iter().product();
    let values: Vec<f32> = (0..count).map(|_| rng.range(-1.0, 1.0) as f32).collect();
    Tensor::from_vec(values, shape, &Device::Cpu).unwrap()
}

fn stock(x: &Tensor, w: &Tensor, b: &Tensor, s: usize, elu: bool) -> Tensor {
    let b = b.reshape((1, b.dim(0).unwrap(), 1, 1)).unwrap();
    let y = x.conv2d(w, 0, s, 1, 1).unwrap().broadcast_add(&b).unwrap();
    if elu { y.elu(1.0).unwrap() } else { y }
}

fn max_abs(t: &Tensor) -> f32 {
    t.abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar().unwrap()
}

fn assert_close(what: &str, got: &Tensor, want: &Tensor) {
    assert_eq!(got.dims(), want.dims(), "{what}: shape");
    let diff = max_abs(&(got - want).unwrap());
    let scale = max_abs(want).max(1e-6);
    assert!(diff <= 1e-4 * scale, "{what}: largest difference {diff} against magnitude {scale}");
}

fn check(case: &Case, seed: u64) {
    for elu in [false, true] {
        check_one(case, seed, elu);
    }
}

fn check_one(case: &Case, seed: u64, elu: bool) {
    let Case { n, c, h, w, o, k, s } = *case;
    let x = Var::from_tensor(&random(&[n, c, h, w], seed)).unwrap();
    let weight = Var::from_tensor(&random(&[o, c, k, k], seed + 1)).unwrap();
    let bias = Var::from_tensor(&random(&[o], seed + 2)).unwrap();
    let fast = conv2d(&x, &weight, &bias, s, true, elu).unwrap();
    let reference = stock(&x, &weight, &bias, s, elu);
    let shape = format!("n{n} c{c} {h}x{w} o{o} k{k} s{s} elu {elu}");
    assert_close(&format!("{shape}: output"), &fast, &reference);
    // A loss whose gradient at the output is a random tensor, so every output element counts.
    let r = random(reference.dims(), seed + 3);
    let grads = |y: &Tensor| (y * &r).unwrap().sum_all().unwrap().backward().unwrap();
    let (g_fast, g_stock) = (grads(&fast), grads(&reference));
    for (name, var) in [("input", &x), ("weight", &weight), ("bias", &bias)] {
        assert_close(
            &format!("{shape}: {name} gradient"),
            g_fast.get(var).unwrap(),
            g_stock.get(var).unwrap(),
        );
    }
    // The same convolution reading NHWC: output and input gradient come back NHWC.
    let x_nhwc = Var::from_tensor(&x.permute((0, 2, 3, 1)).unwrap().contiguous().unwrap()).unwrap();
    let y = conv2d_nhwc(&x_nhwc, &weight, &bias, s, InputLayout::Nhwc, true, elu).unwrap();
    let y_nchw = y.permute((0, 3, 1, 2)).unwrap();
    assert_close(&format!("{shape} NHWC: output"), &y_nchw, &reference);
    let g_nhwc = grads(&y_nchw);
    let dx = g_nhwc.get(&x_nhwc).unwrap().permute((0, 3, 1, 2)).unwrap();
    assert_close(&format!("{shape} NHWC: input gradient"), &dx, g_stock.get(&x).unwrap());
    for (name, var) in [("weight", &weight), ("bias", &bias)] {
        assert_close(
            &format!("{shape} NHWC: {name} gradient"),
            g_nhwc.get(var).unwrap(),
            g_stock.get(var).unwrap(),
        );
    }
}

#[test]
fn every_pilotnet_layer_matches_stock_candle_forward_and_backward() {
    every_pilotnet_layer();
}

/// The kernels are chosen once per process, so the portable ones run in a child process of this
/// test binary: [`portable_kernels_child`], with `PITWALL_KERNELS=portable`.
#[test]
fn the_portable_kernels_match_stock_candle_on_every_machine() {
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "portable_kernels_child", "--ignored", "--nocapture"])
        .env(KERNELS_VAR, "portable")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("1 passed"), "the child ran no test: {text}");
}

#[test]
#[ignore = "run by the_portable_kernels_match_stock_candle_on_every_machine, in its own process"]
fn portable_kernels_child() {
    assert_eq!(simd_name(), "portable", "{KERNELS_VAR} was not honoured");
    every_pilotnet_layer();
    check(&Case { n: 3, c: 36, h: 17, w: 39, o: 10, k: 5, s: 2 }, 7);
    check(&Case { n: 5, c: 3, h: 13, w: 10, o: 7, k: 5, s: 3 }, 8);
}

fn every_pilotnet_layer() {
    // The backbone at 160 x 80, batch 2.
    let layers = [
        (3, 80, 160, 24, 5, 2),
        (24, 38, 78, 36, 5, 2),
        (36, 17, 37, 48, 5, 2),
        (48, 7, 17, 64, 3, 1),
        (64, 5, 15, 64, 3, 1),
    ];
    for (i, (c, h, w, o, k, s)) in layers.into_iter().enumerate() {
        check(&Case { n: 2, c, h, w, o, k, s }, 10 * i as u64);
    }
}

#[test]
fn odd_sizes_strides_and_batches_match_stock_candle() {
    let cases = [
        Case { n: 1, c: 2, h: 9, w: 11, o: 3, k: 3, s: 2 },
        Case { n: 3, c: 5, h: 7, w: 6, o: 4, k: 2, s: 1 },
        Case { n: 1, c: 1, h: 4, w: 4, o: 1, k: 1, s: 1 },
        Case { n: 5, c: 3, h: 13, w: 10, o: 7, k: 5, s: 3 },
        Case { n: 100, c: 48, h: 7, w: 17, o: 64, k: 3, s: 1 },
        Case { n: 100, c: 3, h: 20, w: 30, o: 8, k: 5, s: 2 },
        // Strides above the kernel: some input pixels no tap reaches (their gradient is 0);
        // sizes whose input gradient stock candle gives back at the input's shape.
        Case { n: 2, c: 3, h: 7, w: 9, o: 5, k: 1, s: 2 },
        Case { n: 2, c: 9, h: 11, w: 14, o: 26, k: 2, s: 3 },
        // 36 input channels (24 + 12 lanes), rows of 20 and 19 pixels per stride class.
        Case { n: 3, c: 36, h: 17, w: 39, o: 10, k: 5, s: 2 },
    ];
    for (i, case) in cases.iter().enumerate() {
        check(case, 100 + i as u64);
    }
}

#[test]
fn gradients_match_finite_differences() {
    let (n, c, h, w, o, k, s) = (2, 2, 7, 8, 3, 3, 2);
    let x0 = random(&[n, c, h, w], 7);
    let w0 = random(&[o, c, k, k], 8);
    let b0 = random(&[o], 9);
    // With the fused ELU: its gradient is checked too.
    let loss = |x: &Tensor, wt: &Tensor, b: &Tensor| -> f32 {
        let y = conv2d(x, wt, b, s, true, true).unwrap();
        y.sqr().unwrap().sum_all().unwrap().to_scalar().unwrap()
    };
    let (xv, wv, bv) = (
        Var::from_tensor(&x0).unwrap(),
        Var::from_tensor(&w0).unwrap(),
        Var::from_tensor(&b0).unwrap(),
    );
    let y = conv2d(&xv, &wv, &bv, s, true, true).unwrap();
    let grads = y.sqr().unwrap().sum_all().unwrap().backward().unwrap();
    let gx: Vec<f32> = grads.get(&xv).unwrap().flatten_all().unwrap().to_vec1().unwrap();
    let gw: Vec<f32> = grads.get(&wv).unwrap().flatten_all().unwrap().to_vec1().unwrap();
    let gb: Vec<f32> = grads.get(&bv).unwrap().to_vec1().unwrap();
    let eps = 1e-2f32;
    let nudge = |t: &Tensor, i: usize, by: f32| {
        let mut v: Vec<f32> = t.flatten_all().unwrap().to_vec1().unwrap();
        v[i] += by;
        Tensor::from_vec(v, t.dims(), &Device::Cpu).unwrap()
    };
    for i in [0, 5, 17, 40, 111] {
        let numeric = (loss(&nudge(&x0, i, eps), &w0, &b0) - loss(&nudge(&x0, i, -eps), &w0, &b0))
            / (2.0 * eps);
        assert!(
            (numeric - gx[i]).abs() <= 0.02 * gx[i].abs().max(1.0),
            "x[{i}]: {numeric} vs {}",
            gx[i]
        );
    }
    for i in [0, 9, 23, 53] {
        let numeric = (loss(&x0, &nudge(&w0, i, eps), &b0) - loss(&x0, &nudge(&w0, i, -eps), &b0))
            / (2.0 * eps);
        assert!(
            (numeric - gw[i]).abs() <= 0.02 * gw[i].abs().max(1.0),
            "w[{i}]: {numeric} vs {}",
            gw[i]
        );
    }
    assert_eq!(gb.len(), o);
    for (i, g) in gb.iter().enumerate() {
        let numeric = (loss(&x0, &w0, &nudge(&b0, i, eps)) - loss(&x0, &w0, &nudge(&b0, i, -eps)))
            / (2.0 * eps);
        assert!((numeric - g).abs() <= 0.02 * g.abs().max(1.0), "b[{i}]: {numeric} vs {g}");
    }
}

#[test]
fn the_first_layer_skips_the_input_gradient_and_bad_shapes_are_errors() {
    let x = Var::from_tensor(&random(&[1, 3, 10, 10], 1)).unwrap();
    let weight = Var::from_tensor(&random(&[4, 3, 3, 3], 2)).unwrap();
    let bias = Var::zeros(4, DType::F32, &Device::Cpu).unwrap();
    let grads =
        conv2d(&x, &weight, &bias, 1, false, true).unwrap().sum_all().unwrap().backward().unwrap();
    assert!(grads.get(&x).is_none(), "no input gradient asked for, none computed");
    assert!(grads.get(&weight).is_some());
    let wrong = random(&[4, 2, 3, 3], 3);
    let err = conv2d(&x, &wrong, &bias, 1, true, false).unwrap_err().to_string();
    assert!(err.contains("does not fit"), "{err}");
}
