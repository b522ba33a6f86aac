//! Lid-driven cavity at Re = 100, 400, 1000 on 32², 64², 128² against Ghia, Ghia & Shin (1982)
//! (`shared/reference/validation-data.md` §1).
//!
//! Steady SIMPLEC (bounded linear-upwind convection, U relaxed 0.95) until both initial
//! residuals are below 1e-6. Per Re and grid it prints max |Δu| on x = 0.5 and max |Δv| on
//! y = 0.5 against the tables, and the self-convergence of the centre-line profiles
//! (max change between successive grids and its observed order). Table II's entry Re = 400,
//! x = 0.9063 (v = −0.23827) is inconsistent with its neighbours (see
//! `xdem_cfd::sample::GHIA_SUSPECT_ENTRY`); the error is printed with and without it. The last
//! line is `ghia_max_abs_err=VALUE`: the worst max(|Δu|, |Δv|) over the three Re on the finest
//! grid, without that one entry; the line before it gives the value over all points.
//!
//! Run: `cargo run --release --example cfd_cavity [max_n]` (default 128).

use std::time::Instant;
use xdem_cfd::fluid::{Exchange, FluidSolver};
use xdem_cfd::pimple::{PimpleParams, cavity_case};
use xdem_cfd::sample::{ghia, ghia_compare};

/// Lid-driven cavity at Re = 100, 400, 1000 against Ghia, Ghia & Shin (1982).
#[derive(clap::Parser)]
#[command(name = "cfd_cavity")]
struct Cli {
    /// Finest grid (32, 64 or 128 cells a side)
    #[arg(default_value_t = 128)]
    max_n: usize,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let Cli { max_n } = clap::Parser::parse();
    let grids: Vec<usize> = [32, 64, 128].into_iter().filter(|&n| n <= max_n).collect();
    let finest = *grids.last().ok_or("max_n must be at least 32")?;
    let mut worst_finest: f64 = 0.0;
    let mut worst_finest_all_points: f64 = 0.0;
    for (table, &re) in ghia::REYNOLDS.iter().enumerate() {
        let mut previous_profile: Option<Vec<f64>> = None;
        let mut previous_change: Option<f64> = None;
        for &n in &grids {
            let start = Instant::now();
            let mut params = PimpleParams::steady_simplec(20_000, 1e-6);
            params.relaxation_u = 0.95;
            let mut solver = cavity_case(n, re, params)?;
            let report = solver.advance(1.0, &Exchange::default())?;
            let c = ghia_compare(solver.mesh(), &solver.velocity, table, 0.05);
            let profile: Vec<f64> = c.u.iter().chain(&c.v).copied().collect();
            let change = previous_profile.as_ref().map(|p| {
                p.iter()
                    .zip(&profile)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            });
            let order = match (previous_change, change) {
                (Some(a), Some(b)) => format!("{:.2}", (a / b).log2()),
                _ => "-".into(),
            };
            let suspect = if c.max_dv_without_suspect < c.max_dv {
                format!(
                    " (max|dv| without Re=400 x=0.9063: {:.5})",
                    c.max_dv_without_suspect
                )
            } else {
                String::new()
            };
            println!(
                "Re={re:>5} n={n:>4}: max|du|={:.5} max|dv|={:.5}{suspect} | change from previous \
                 grid={} observed order={order} | SIMPLEC iterations={} converged={} continuity={:.1e} \
                 time={:.1}s",
                c.max_du,
                c.max_dv,
                change.map_or("-".into(), |x| format!("{x:.5}")),
                report.outer_iterations,
                report.converged,
                report.continuity_error,
                start.elapsed().as_secs_f64()
            );
            previous_profile = Some(profile);
            previous_change = change;
            if n == finest {
                worst_finest = worst_finest.max(c.max_du.max(c.max_dv_without_suspect));
                worst_finest_all_points = worst_finest_all_points.max(c.max_du.max(c.max_dv));
            }
        }
    }
    println!("ghia_max_abs_err_all_points={worst_finest_all_points:.5}");
    println!("ghia_max_abs_err={worst_finest:.5}");
    Ok(())
}
