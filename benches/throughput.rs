//! Throughput benchmarks (criterion): the CPU kernel (scalar and 8 lanes),
//! a GPU batch including submit and readback, an ensemble batch (every
//! realism term on) on both, and ANFIS training.
//! Elements are particle-steps (or sample-epochs for training).
//! `cargo bench`; `quadtune bench` gives the same rates side by side.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use quadtune::anfis::train::{genfis1, train, MfKind, TrainOptions};
use quadtune::backend::bench::bench_swarm;
use quadtune::backend::cpu::{CpuBackend, Width};
use quadtune::backend::gpu::{GpuBackend, GpuOptions};
use quadtune::backend::{Backend, Batch};
use quadtune::config::Config;
use quadtune::controllers::{training_data, Families};
use quadtune::tune::bench::{bench_params, ensemble_bench_params};
use std::time::Duration;

const STEPS: u32 = 1000;

fn flights(c: &mut Criterion) {
    let cfg = Config::default();
    let fam = Families::train(&cfg).unwrap();
    let params = [bench_params(&cfg, Some(&fam), STEPS).unwrap()];
    let mut g = c.benchmark_group("flights");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    for (name, width, threads, n) in [
        ("cpu_scalar_1thread", Width::Scalar, 1, 64usize),
        ("cpu_8lanes_1thread", Width::Lanes8, 1, 512),
        ("cpu_8lanes_all_threads", Width::Lanes8, 0, 4096),
    ] {
        let mut b = CpuBackend::with_width(threads, width).unwrap();
        let gains = bench_swarm(n, 7);
        g.throughput(Throughput::Elements(n as u64 * STEPS as u64));
        g.bench_function(name, |bch| {
            bch.iter(|| {
                b.run(&Batch {
                    controllers: &[],
                    thresholds: &[],
                    scenarios: &params,
                    gains: &gains,
                })
                .unwrap()
            })
        });
    }
    match GpuBackend::new(&GpuOptions::default()) {
        Ok(mut gpu) => {
            let n = 20_000;
            let gains = bench_swarm(n, 7);
            g.throughput(Throughput::Elements(n as u64 * STEPS as u64));
            g.bench_function("gpu_batch_with_readback", |bch| {
                bch.iter(|| {
                    gpu.run(&Batch {
                        controllers: &[],
                        thresholds: &[],
                        scenarios: &params,
                        gains: &gains,
                    })
                    .unwrap()
                })
            });
        }
        Err(e) => eprintln!("no GPU adapter, skipping the GPU bench: {e:#}"),
    }
    g.finish();
}

/// An ensemble batch: 64 particles in each of 16 robust-preset scenarios
/// (every realism term on), both backends.
fn ensemble_batch(c: &mut Criterion) {
    let cfg = Config::from_toml_str(include_str!("../config/robust.toml"), "robust").unwrap();
    let fam = Families::train(&cfg).unwrap();
    let params = ensemble_bench_params(&cfg, Some(&fam), 16, STEPS).unwrap();
    let gains = bench_swarm(64, 7);
    let mut g = c.benchmark_group("ensemble");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    g.throughput(Throughput::Elements((64 * 16) as u64 * STEPS as u64));
    let batch = Batch {
        controllers: &[],
        thresholds: &[],
        scenarios: &params,
        gains: &gains,
    };
    let mut cpu = CpuBackend::new(0).unwrap();
    g.bench_function("cpu_64x16_realism", |b| {
        b.iter(|| cpu.run_results(&batch).unwrap())
    });
    if let Ok(mut gpu) = GpuBackend::new(&GpuOptions::default()) {
        g.bench_function("gpu_64x16_realism", |b| {
            b.iter(|| gpu.run_results(&batch).unwrap())
        });
    }
    g.finish();
}

fn anfis_training(c: &mut Criterion) {
    let cfg = Config::default();
    let data = &training_data(&cfg)[0];
    let (trn, chk) = data.split(0.7, 1);
    let init = genfis1("bench", &trn, &[3, 3], MfKind::Gauss, &[]).unwrap();
    let opts = TrainOptions::default();
    let mut g = c.benchmark_group("anfis");
    g.sample_size(10);
    g.throughput(Throughput::Elements((trn.len() * opts.epochs) as u64));
    g.bench_function("hybrid_learning_xy_20_epochs", |b| {
        b.iter(|| train(init.clone(), &trn, Some(&chk), &opts).unwrap())
    });
    g.finish();
}

criterion_group!(benches, flights, ensemble_batch, anfis_training);
criterion_main!(benches);
