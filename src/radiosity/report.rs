//! `radioray render --stats`: pass 1's sources in shooting order and the energy balance.

use std::fmt::Write as _;

use super::pass1::EnergyReport;

fn rgb(v: [f64; 3]) -> String {
    format!("({:.4e}, {:.4e}, {:.4e})", v[0], v[1], v[2])
}

pub fn format_report(r: &EnergyReport) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "pass 1: {} steps (sources in shooting order)", r.steps.len());
    let _ = writeln!(out, "  step  shooter                         power (W, rgb)                            landed  scale(g)  unshot    imbalance");
    for (i, s) in r.steps.iter().enumerate() {
        let _ = writeln!(
            out,
            "  {:>4}  {:<30}  {:<40}  {:>6.4}  {:>8.4}  {:>8.5}  {:>+9.2e}",
            i + 1,
            s.shooter,
            rgb(s.power),
            s.landed,
            s.scale[1],
            s.unshot_fraction,
            s.imbalance
        );
    }
    let _ = writeln!(out, "energy balance (W, per channel r, g, b):");
    let _ = writeln!(out, "  emitted            {}", rgb(r.emitted));
    let _ = writeln!(out, "  absorbed in pass 1 {}", rgb(r.absorbed));
    let _ = writeln!(out, "  escaped the scene  {}", rgb(r.escaped));
    let _ = writeln!(out, "  unshot             {}", rgb(r.unshot));
    let share: [f64; 3] = std::array::from_fn(|c| if r.emitted[c] > 0.0 { r.indirect[c] / r.emitted[c] } else { 0.0 });
    let _ = writeln!(out, "  indirect term Σ I_i A_i {} = {} of emitted", rgb(r.indirect), rgb(share));
    let _ = writeln!(out, "  rho_avg {}  energy factor R {}  ambient {}", rgb(r.rho_avg), rgb(r.energy_factor), rgb(r.ambient));
    let _ = writeln!(out, "  imbalance (emitted - absorbed - escaped - unshot) / emitted: {}", rgb(r.imbalance()));
    out
}
