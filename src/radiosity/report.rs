//! `radioray render --stats`: pass 1's sources in shooting order and the photons' energy
//! balance.

use std::fmt::Write as _;

use super::energy::EnergyReport;

fn rgb(v: [f64; 3]) -> String {
    format!("({:.4e}, {:.4e}, {:.4e})", v[0], v[1], v[2])
}

pub fn format_report(r: &EnergyReport) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "pass 1: {} steps (sources in shooting order)", r.steps.len());
    let _ = writeln!(
        out,
        "  step  shooter                         power (W, rgb)                            escaped  in flight  unshot    imbalance"
    );
    for (i, s) in r.steps.iter().enumerate() {
        let g = |v: [f64; 3]| if s.photons.shot[1] > 0.0 { v[1] / s.photons.shot[1] } else { 0.0 };
        let _ = writeln!(
            out,
            "  {:>4}  {:<30}  {:<40}  {:>7.4}  {:>9.5}  {:>8.5}  {:>+9.2e}",
            i + 1,
            s.shooter,
            rgb(s.power),
            g(s.photons.escaped),
            g(s.photons.in_flight),
            s.unshot_fraction,
            s.photons.imbalance()[1]
        );
    }
    let p = &r.photons;
    let _ =
        writeln!(out, "energy balance of the photons (W, per channel r, g, b; escaped etc. in green as a fraction):");
    let _ = writeln!(out, "  emitted by the emitters   {}", rgb(r.emitted));
    let _ = writeln!(out, "  shot (photons' power)     {}", rgb(p.shot));
    let _ = writeln!(out, "  absorbed                  {}", rgb(p.absorbed));
    let _ = writeln!(out, "  escaped the scene         {}", rgb(p.escaped));
    let _ = writeln!(
        out,
        "  passed to later sources   {}   (they shot {} beyond their emission)",
        rgb(p.passed),
        rgb(r.reshot)
    );
    let _ = writeln!(
        out,
        "  in flight after {} flights {}   (tail q {}, factor {})",
        crate::gpu::layout::photon::MAX_FLIGHTS,
        rgb(p.in_flight),
        rgb(r.tail_q),
        rgb(r.tail_factor)
    );
    let _ = writeln!(out, "  stopped by the segment cap {}", rgb(p.capped));
    let _ = writeln!(out, "  Russian roulette: ended {}, gained {}", rgb(p.roulette_lost), rgb(p.roulette_gained));
    let _ = writeln!(
        out,
        "  imbalance (shot - absorbed - escaped - passed - in flight - capped - roulette ended + gained) / shot: {}",
        rgb(r.imbalance())
    );
    let _ = writeln!(
        out,
        "  indirect component lands  {} (Σ over faces and sides of irradiance × area)",
        rgb(r.indirect_landed)
    );
    let _ = writeln!(
        out,
        "  patches (--indirect patch): {} ({} faces cut into cells about {:.4} scene units on a side; {} mesh clusters \
         of {} small mesh faces, in cells about {:.4})",
        r.patches.count,
        r.patches.faces_split,
        r.patches.cell_size,
        r.patches.clusters,
        r.patches.clustered_faces,
        r.patches.cluster_cell
    );
    let e = r.patches.predicted_error;
    let _ = writeln!(
        out,
        "  photons per patch: {:.0} (median lit patch side, as equal deposits); predicted error of the patches' \
         term: ({:.2} %, {:.2} %, {:.2} %) (the term's relative RMS standard error over the scene)",
        r.patches.photons_per_patch,
        100.0 * e[0],
        100.0 * e[1],
        100.0 * e[2]
    );
    let _ = writeln!(
        out,
        "  cells smoothed for the photons' noise: {:.1} % of the cut faces' area (where it lowers the predicted error)",
        100.0 * r.patches.smoothed
    );
    let p = r.patches.correction;
    let _ = writeln!(
        out,
        "  --indirect adaptive corrects the patches' model at a gather hit with probability {:.3} / {:.3} / {:.3} \
         (min / median / max over the patch sides)",
        p[0], p[1], p[2]
    );
    let c = &r.caustics;
    if c.slots == 0 {
        let _ = writeln!(out, "  caustic map: none (no mirror or glass, or --no-caustic-map)");
    } else {
        let _ = writeln!(
            out,
            "  caustic map: {} of {} caustic photons mapped, k = {} neighbours, radius {:.4} / {:.4} / {:.4} \
             (min / median / max); {} too sparse went to the patches; power mapped {}, to patches {}{}",
            c.mapped,
            c.landed,
            c.neighbours,
            c.radius_min,
            c.radius_median,
            c.radius_max,
            c.to_patches,
            rgb(c.mapped_power),
            rgb(c.patch_power),
            if c.slots_full {
                format!("; only the first {} photons had a slot, the rest keep caustics in the patches", c.slots)
            } else {
                String::new()
            }
        );
    }
    match &r.paper {
        Some(paper) => {
            let _ = writeln!(
                out,
                "  the paper's (--indirect paper): rho_avg {}  energy factor R {}  ambient {}",
                rgb(r.rho_avg),
                rgb(paper.energy_factor),
                rgb(paper.ambient)
            );
        }
        None => {
            let _ = writeln!(out, "  the paper's (--indirect paper): rho_avg {} ≥ 1, R undefined", rgb(r.rho_avg));
        }
    }
    out
}
