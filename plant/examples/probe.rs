use plant::*;
fn main() {
    for kind in [AeroKind::Ghv, AeroKind::GhvPoly] {
        let t0 = std::time::Instant::now();
        let p = build_plant(kind, None).unwrap();
        println!("{:?} build {:?}", kind, t0.elapsed());
        for (m, h, w) in [
            (6.0, 80000.0, 200000.0),
            (4.9, 68000.0, 230000.0),
            (7.1, 92000.0, 160000.0),
            (5.0, 70000.0, 225000.0),
            (7.0, 90000.0, 225000.0),
        ] {
            let t0 = std::time::Instant::now();
            match trim::trim(&p, m, h, w, &Default::default()) {
                Ok(t) => {
                    let lin = linearize::linearize(&p, &t.state, &t.input);
                    println!(
                        "M{m} h{h} W{w}: alpha {:.3} elev {:.3} er {:.4} res {:.2e} it {} ({:?})",
                        t.alpha_deg,
                        t.input[1],
                        t.input[3],
                        t.residual_norm,
                        t.iterations,
                        t0.elapsed()
                    );
                    let ev = lin.eigenvalues();
                    println!(
                        "   eig {:?}",
                        ev.iter()
                            .map(|e| format!("{:.4}{:+.4}i", e.0, e.1))
                            .collect::<Vec<_>>()
                    );
                }
                Err(e) => println!("{e}"),
            }
        }
    }
}
