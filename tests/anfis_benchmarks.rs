//! Jang (1993)'s own benchmark problems for the hybrid learning rule.
//!
//! Jang, "ANFIS: Adaptive-Network-Based Fuzzy Inference System", IEEE Trans.
//! SMC 23(3), 1993. Example 1 models the two-input sinc on an 11×11 grid with
//! 4 generalised-bell MFs per input (16 rules); Example 3 predicts the
//! Mackey–Glass series (τ = 17) from x(t−18), x(t−12), x(t−6), x(t) with 2
//! MFs each (16 rules), 500 training and 500 checking points, and reports
//! RMSE ≈ 0.0016 training / 0.0015 checking after 500 epochs (as we recall
//! the paper's figures; the paper itself is not in this repository to
//! re-check). We run far fewer epochs in the tests.

use quadtune::anfis::data::DataSet;
use quadtune::anfis::train::{genfis1, train, MfKind, TrainOptions};

fn sinc(v: f64) -> f64 {
    if v == 0.0 {
        1.0
    } else {
        v.sin() / v
    }
}

#[test]
fn two_input_sinc_on_jangs_grid() {
    let mut d = DataSet::new(2);
    for i in 0..11 {
        for j in 0..11 {
            let (x, y) = (-10.0 + 2.0 * i as f64, -10.0 + 2.0 * j as f64);
            d.push(&[x, y], sinc(x) * sinc(y));
        }
    }
    let init = genfis1("sinc", &d, &[4, 4], MfKind::Bell, &[]).unwrap();
    let opts = TrainOptions {
        epochs: 250,
        initial_step: 0.1,
        ..Default::default()
    };
    let t = train(init, &d, None, &opts).unwrap();
    let first = t.history[0].train_rmse;
    let best = t
        .history
        .iter()
        .map(|h| h.train_rmse)
        .fold(f64::INFINITY, f64::min);
    eprintln!(
        "sinc: epoch 1 RMSE {first:.5}, best {best:.5} at epoch {}",
        t.best_epoch
    );
    // Measured: least squares alone on genfis1's start (epoch 1) gives 0.1050;
    // 250 hybrid epochs (initial step 0.1) reach 0.0422 with MATLAB's step
    // rule (0.0322 with quadtune 0.1's looser rule, which grew the step every
    // epoch). A broken LS step moves the first number, a broken premise
    // gradient leaves the second near the first.
    assert!(
        (0.09..0.12).contains(&first),
        "epoch-1 (least squares only) RMSE {first}"
    );
    assert!(best < 0.045, "sinc RMSE after premise learning {best}");
    assert_eq!(t.fis.rmse(&d), best);
}

/// x(t) of the Mackey–Glass equation ẋ = 0.2x(t−τ)/(1+x(t−τ)¹⁰) − 0.1x, at integer t,
/// by RK4 with step 0.1 and the delayed term linearly interpolated.
fn mackey_glass(n: usize) -> Vec<f64> {
    let h = 0.1;
    let per = 10;
    let lag = 170;
    let mut x = vec![1.2f64];
    let delayed = |x: &Vec<f64>, k: isize| if k < 0 { 0.0 } else { x[k as usize] };
    let f = |x: f64, xd: f64| 0.2 * xd / (1.0 + xd.powi(10)) - 0.1 * x;
    for k in 0..n * per {
        let xk = x[k];
        let d0 = delayed(&x, k as isize - lag);
        let d1 = delayed(&x, k as isize + 1 - lag);
        let dm = 0.5 * (d0 + d1);
        let k1 = f(xk, d0);
        let k2 = f(xk + 0.5 * h * k1, dm);
        let k3 = f(xk + 0.5 * h * k2, dm);
        let k4 = f(xk + h * k3, d1);
        x.push(xk + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4));
    }
    (0..n).map(|t| x[t * per]).collect()
}

#[test]
fn mackey_glass_prediction_like_jang() {
    let x = mackey_glass(1200);
    let mut all = DataSet::new(4);
    for t in 118..1118 {
        all.push(&[x[t - 18], x[t - 12], x[t - 6], x[t]], x[t + 6]);
    }
    let mut trn = DataSet::new(4);
    let mut chk = DataSet::new(4);
    for i in 0..1000 {
        let t = if i < 500 { &mut trn } else { &mut chk };
        t.push(all.row(i), all.y[i]);
    }
    let init = genfis1("mg", &trn, &[2, 2, 2, 2], MfKind::Bell, &[]).unwrap();
    let opts = TrainOptions {
        epochs: 10,
        ..Default::default()
    };
    let t = train(init, &trn, Some(&chk), &opts).unwrap();
    let h = &t.history;
    let best_chk = h
        .iter()
        .filter_map(|r| r.check_rmse)
        .fold(f64::INFINITY, f64::min);
    eprintln!(
        "mackey-glass: epoch 1 train {:.5} check {:.5}; best check {best_chk:.5} at epoch {}",
        h[0].train_rmse,
        h[0].check_rmse.unwrap(),
        t.best_epoch
    );
    // Measured: epoch 1 train 0.00281 / check 0.00362, best check 0.00327 after
    // 10 epochs (Jang: 0.0015 after 500 epochs). Both are tight enough that a
    // broken LS (error ≫ 0.01) or a gradient that raises the error fails.
    assert!(
        h[0].train_rmse < 0.004,
        "epoch-1 training RMSE {}",
        h[0].train_rmse
    );
    assert!(best_chk < 0.0035, "Mackey–Glass checking RMSE {best_chk}");
    assert!(
        best_chk < h[0].check_rmse.unwrap(),
        "premise learning did not lower the checking error"
    );
    assert!(
        h.last().unwrap().train_rmse <= h[0].train_rmse,
        "training error grew"
    );
    assert_eq!(
        t.fis.rmse(&chk),
        best_chk,
        "the FIS kept is the best checking one"
    );
}
