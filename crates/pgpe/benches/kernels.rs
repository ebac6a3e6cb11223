//! # Inner kernels of `pgpe::fast`: the normal samplers, ask, tell
//!
//! `cargo bench -p pgpe --bench kernels`. The sampler group compares, per f32 normal,
//! rand_distr's Ziggurat on ChaCha8 (the project's generator) with the counter-based
//! Philox4x32-10 + inverse-CDF sampler of `pgpe::fast::noise` (dispatched to AVX2 /
//! AVX-512 when available, and its portable baseline-x86-64 build). The ranks group
//! compares `Ranks::of` (integer keys sorted) with the comparison sort it replaced
//! (indices sorted with a `total_cmp` closure).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pgpe::fast::noise::{CHUNK, NoiseStream};
use pgpe::fast::shaping::RankShaping;
use pgpe::fast::{Engine, EngineSettings};
use pgpe::strategy::shaping::Ranks;
use rand_distr::{Distribution, StandardNormal};

fn sampler(c: &mut Criterion) {
    let mut g = c.benchmark_group("sampler");
    g.throughput(Throughput::Elements(CHUNK as u64));
    let mut out = [0f32; CHUNK];
    let mut rng = pgpe::rng::rng_from_seed(1);
    g.bench_function("ziggurat_chacha8_f32", |b| {
        b.iter(|| {
            for z in out.iter_mut() {
                *z = StandardNormal.sample(&mut rng);
            }
            black_box(&out);
        })
    });
    let s = NoiseStream::new(1, 0);
    g.bench_function("philox_invcdf_f32", |b| {
        b.iter(|| {
            s.fill(black_box(3), 0, &mut out);
            black_box(&out);
        })
    });
    g.bench_function("philox_invcdf_f32_portable", |b| {
        b.iter(|| {
            s.fill_portable(black_box(3), 0, &mut out);
            black_box(&out);
        })
    });
    g.finish();
}

fn generation(c: &mut Criterion) {
    let mut g = c.benchmark_group("generation");
    for (n, p) in [(100usize, 100usize), (10_000, 200)] {
        let mut es = Engine::new(EngineSettings::default(), &vec![1.0; n], 0.1, p / 2)
            .expect("valid settings");
        let mut shaping = RankShaping::new(p / 2, 0.1).expect("valid step size");
        let mut pop = es.new_population();
        let fitness: Vec<f64> = (0..p).map(|i| ((i * 37) % p) as f64).collect();
        g.throughput(Throughput::Elements((n * p) as u64));
        g.bench_function(format!("ask_{n}x{p}"), |b| {
            b.iter(|| es.ask(0, black_box(&mut pop)).expect("sized"))
        });
        g.bench_function(format!("ask_tell_{n}x{p}"), |b| {
            b.iter(|| {
                es.ask(0, &mut pop).expect("sized");
                let (a, b) = shaping.shape(black_box(&fitness)).expect("valid fitness");
                es.tell(Some(&pop), a, b).expect("valid coefficients");
            })
        });
    }
    g.finish();
}

fn ranks(c: &mut Criterion) {
    let mut g = c.benchmark_group("ranks");
    for p in [100usize, 256, 1000] {
        // distinct returns in a scrambled order, as a generation's are
        let returns: Vec<f64> = (0..p)
            .map(|i| ((i * 7919) % p) as f64 * 0.37 - 11.0)
            .collect();
        let mut ranks = Ranks::default();
        g.bench_function(format!("ranks_{p}"), |b| {
            b.iter(|| black_box(ranks.of(black_box(&returns))[0]))
        });
        let (mut order, mut out) = (Vec::<u32>::new(), vec![0u32; p]);
        g.bench_function(format!("closure_sort_{p}"), |b| {
            b.iter(|| {
                let r = black_box(&returns);
                order.clear();
                order.extend(0..p as u32);
                order.sort_unstable_by(|&a, &b| {
                    r[a as usize].total_cmp(&r[b as usize]).then(a.cmp(&b))
                });
                for (rank, &i) in order.iter().enumerate() {
                    out[i as usize] = rank as u32;
                }
                black_box(out[0])
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .without_plots()
        .sample_size(20)
        .warm_up_time(std::time::Duration::from_millis(300))
        .measurement_time(std::time::Duration::from_secs(1));
    targets = sampler, generation, ranks
}
criterion_main!(benches);
