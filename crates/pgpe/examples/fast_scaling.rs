//! # How the cost of one f32 PGPE generation grows with dim and popsize
//!
//! Times ask + tell of the `pgpe` strategy with the peers' flavour
//! ([`pgpe::bench::optimizer_config`]: the `clipup` preset in f32, materialised population,
//! all threads; the sphere's evaluation excluded) for
//! N ∈ {10², …, 10⁶} parameters and P ∈ {16, 64, 256} candidates, medians of repeated
//! generations, and writes
//! `docs/figures/fast_scaling.png` (log-log) and `docs/figures/fast_scaling.csv`.
//!
//! `cargo run --release -p pgpe --example fast_scaling [-- OUT_DIR]`

use std::time::Instant;

use pgpe::bench::optimizer_config;
use pgpe::strategy::Noise;
use pgpe::strategy::Pgpe;
use plotters::prelude::*;

const DIMS: [usize; 5] = [100, 1_000, 10_000, 100_000, 1_000_000];
const POPSIZES: [usize; 3] = [16, 64, 256];

/// Median ask + tell seconds of one (N, P) cell.
fn gen_seconds(n: usize, p: usize) -> f64 {
    let mut es =
        Pgpe::new(optimizer_config(p, Noise::Counter), vec![1.0; n], None).expect("valid settings");
    let mut rng = pgpe::rng::rng_from_seed(0);
    let mut pop = vec![0f32; n * p];
    let mut fit = vec![0.0; p];
    let reps = (2e8 / (n * p) as f64).clamp(3.0, 200.0) as usize;
    let mut times = Vec::with_capacity(reps);
    for rep in 0..reps + 1 {
        let t0 = Instant::now();
        es.ask_f32(&mut rng, &mut pop).expect("sized");
        let t_ask = t0.elapsed().as_secs_f64();
        for (f, x) in fit.iter_mut().zip(pop.chunks_exact(n)) {
            *f = -x.iter().map(|&v| f64::from(v * v)).sum::<f64>();
        }
        let t1 = Instant::now();
        es.tell_f32(&pop, &fit).expect("finite fitness");
        if rep > 0 {
            times.push(t_ask + t1.elapsed().as_secs_f64());
        }
    }
    times.sort_unstable_by(f64::total_cmp);
    times[times.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::path::PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "docs/figures".to_string()),
    );
    std::fs::create_dir_all(&out)?;
    let mut csv = String::from("n,p,gen_ms,ns_per_entry\n");
    let mut series = Vec::new();
    for &p in &POPSIZES {
        let mut pts = Vec::new();
        for &n in &DIMS {
            let t = gen_seconds(n, p);
            let per = t * 1e9 / (n * p) as f64;
            println!(
                "N={n:>8} P={p:>4}: {:10.4} ms  ({per:.3} ns per population entry)",
                t * 1e3
            );
            csv.push_str(&format!("{n},{p},{},{per}\n", t * 1e3));
            pts.push((n as f64, t * 1e3));
        }
        series.push((p, pts));
    }
    std::fs::write(out.join("fast_scaling.csv"), csv)?;
    pgpe::output::ensure_font()?;
    let png = out.join("fast_scaling.png");
    let root = BitMapBackend::new(&png, (900, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let threads = rayon::current_num_threads();
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("pgpe::fast ask + tell (f32, ClipUp, {threads} threads)"),
            ("sans-serif", 22),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d((50f64..2e6).log_scale(), (1e-3f64..1e4).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("parameters N")
        .y_desc("ms per generation (median)")
        .x_label_formatter(&|x| format!("{x:e}"))
        .y_label_formatter(&|y| format!("{y:e}"))
        .label_style(("sans-serif", 15))
        .draw()?;
    for (i, (p, pts)) in series.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))?
            .label(format!("P = {p}"))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
        chart.draw_series(pts.iter().map(|&pt| Circle::new(pt, 4, color.filled())))?;
    }
    // Reference slope: time ∝ N·P (one line through the largest cell of P = 256).
    if let Some(&(n_ref, t_ref)) = series.last().and_then(|(_, pts)| pts.last()) {
        let line = [(100.0, t_ref * 100.0 / n_ref), (n_ref, t_ref)];
        chart
            .draw_series(LineSeries::new(line, BLACK.mix(0.4).stroke_width(1)))?
            .label("∝ N (P = 256)")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.mix(0.4)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()?;
    root.present()?;
    println!("wrote {}", png.display());
    Ok(())
}
