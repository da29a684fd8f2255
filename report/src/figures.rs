//! The report's figures, after the spec's Figures 32-48: time histories as a table of
//! panels (one line per recorded column), the scheduling point's path through the grid
//! that was flown, and the spectra against the nominal twin.

use crate::data::Aligned;
use crate::plot::{path_panels, spectra_panels, time_panels, Panel, Series, Spectrum, PALETTE};
use crate::spectra::SpecRow;
use bus_schema::{GuidanceCommand, InnerLoopRef, PlantState, SurfaceCommand};
use controller::schedule::Grid;
use std::path::{Path, PathBuf};

/// Where a plotted column comes from (sampled-and-held onto the truth ticks).
#[derive(Clone, Copy)]
enum Col {
    /// Plant truth.
    Truth(fn(&PlantState) -> f64),
    /// Plant truth, an angle or rate converted from radians to degrees.
    TruthDeg(fn(&PlantState) -> f64),
    /// Guidance command.
    Guidance(fn(&GuidanceCommand) -> f64),
    /// Inner-loop reference.
    Ref(fn(&InnerLoopRef) -> f64),
    /// Surface command.
    Cmd(fn(&SurfaceCommand) -> f64),
}

impl Col {
    fn values(self, a: &Aligned) -> Vec<f64> {
        match self {
            Col::Truth(f) => a.col(f),
            Col::TruthDeg(f) => a.col(|x| f(x).to_degrees()),
            Col::Guidance(f) => a.guidance.iter().map(f).collect(),
            Col::Ref(f) => a.refs.iter().map(f).collect(),
            Col::Cmd(f) => a.commands.iter().map(f).collect(),
        }
    }
}

/// One curve: label, column, palette index, dashed (commands and references are).
type Line = (&'static str, Col, usize, bool);

/// One panel: y-axis label and its curves.
type PanelSpec = (&'static str, &'static [Line]);

/// One time-history figure: file, title, panels.
type Figure = (&'static str, &'static str, &'static [PanelSpec]);

const fn solid(label: &'static str, col: Col) -> Line {
    (label, col, 0, false)
}

const fn cmd(label: &'static str, col: Col) -> Line {
    (label, col, 1, true)
}

const MACH: Col = Col::Truth(|x| x.mach);
const ALT: Col = Col::Truth(|x| x.alt_ft);
const PHI: Col = Col::TruthDeg(|x| x.phi_rad);
const THETA: Col = Col::TruthDeg(|x| x.theta_rad);
const PSI: Col = Col::TruthDeg(|x| x.psi_rad);
const BETA: Col = Col::TruthDeg(|x| x.beta_rad);

/// Every time-history figure, in report order.
const TIME_FIGURES: &[Figure] = &[
    (
        "outer_loop.png",
        "outer loop: commands vs outputs (Fig. 33)",
        &[
            (
                "Mach",
                &[
                    cmd("Mach cmd", Col::Guidance(|x| x.mach_cmd)),
                    solid("Mach", MACH),
                ],
            ),
            (
                "altitude (ft)",
                &[
                    cmd("alt cmd", Col::Guidance(|x| x.alt_cmd_ft)),
                    solid("alt", ALT),
                ],
            ),
            (
                "beta (deg)",
                &[
                    cmd("beta cmd", Col::Guidance(|x| x.beta_cmd_rad.to_degrees())),
                    solid("beta", BETA),
                ],
            ),
            (
                "psi (deg)",
                &[
                    cmd("psi cmd", Col::Guidance(|x| x.heading_cmd_rad.to_degrees())),
                    solid("psi", PSI),
                ],
            ),
        ],
    ),
    (
        "inner_loop.png",
        "inner loop: references vs outputs (Fig. 32)",
        &[
            (
                "phi (deg)",
                &[
                    cmd("phi ref", Col::Ref(|x| x.phi_ref_rad.to_degrees())),
                    solid("phi", PHI),
                ],
            ),
            (
                "theta (deg)",
                &[
                    cmd("theta ref", Col::Ref(|x| x.theta_ref_rad.to_degrees())),
                    solid("theta", THETA),
                ],
            ),
            (
                "beta (deg)",
                &[
                    cmd("beta ref", Col::Ref(|x| x.beta_ref_rad.to_degrees())),
                    solid("beta", BETA),
                ],
            ),
            (
                "Mach",
                &[
                    cmd("Mach ref", Col::Ref(|x| x.mach_ref)),
                    solid("Mach", MACH),
                ],
            ),
        ],
    ),
    (
        "surfaces.png",
        "control surfaces (Fig. 35)",
        &[
            (
                "aileron (deg)",
                &[solid("aileron", Col::Cmd(|x| x.aileron_deg))],
            ),
            (
                "elevator (deg)",
                &[solid("elevator", Col::Cmd(|x| x.elevator_deg))],
            ),
            (
                "elevons (deg)",
                &[
                    solid("left", Col::Cmd(|x| x.left_elevon_deg)),
                    ("right", Col::Cmd(|x| x.right_elevon_deg), 1, true),
                ],
            ),
            (
                "rudder (deg)",
                &[solid("rudder", Col::Cmd(|x| x.rudder_deg))],
            ),
            (
                "equivalence ratio",
                &[solid(
                    "equivalence ratio",
                    Col::Cmd(|x| x.equivalence_ratio),
                )],
            ),
        ],
    ),
    (
        "body_angles.png",
        "body-axis angles (Figs. 36, 38)",
        &[
            ("phi (deg)", &[solid("phi", PHI)]),
            ("theta (deg)", &[solid("theta", THETA)]),
            ("psi (deg)", &[solid("psi", PSI)]),
        ],
    ),
    (
        "stability_angles.png",
        "stability-axis angles (Figs. 37, 38)",
        &[
            (
                "alpha (deg)",
                &[solid("alpha", Col::TruthDeg(|x| x.alpha_rad))],
            ),
            ("beta (deg)", &[solid("beta", BETA)]),
            (
                "gamma (deg)",
                &[solid("gamma", Col::TruthDeg(|x| x.gamma_rad))],
            ),
        ],
    ),
    (
        "rates.png",
        "angular rates (Figs. 39, 40)",
        &[
            ("p (deg/s)", &[solid("p", Col::TruthDeg(|x| x.p_radps))]),
            ("q (deg/s)", &[solid("q", Col::TruthDeg(|x| x.q_radps))]),
            ("r (deg/s)", &[solid("r", Col::TruthDeg(|x| x.r_radps))]),
        ],
    ),
    (
        "velocities.png",
        "body velocities (Fig. 41)",
        &[
            ("u (ft/s)", &[solid("u", Col::Truth(|x| x.u_fps))]),
            ("v (ft/s)", &[solid("v", Col::Truth(|x| x.v_fps))]),
            ("w (ft/s)", &[solid("w", Col::Truth(|x| x.w_fps))]),
        ],
    ),
    (
        "position.png",
        "position (Fig. 42)",
        &[
            ("north (ft)", &[solid("north", Col::Truth(|x| x.north_ft))]),
            ("east (ft)", &[solid("east", Col::Truth(|x| x.east_ft))]),
            ("altitude (ft)", &[solid("altitude", ALT)]),
        ],
    ),
    (
        "mass_properties.png",
        "mass properties and thrust (Fig. 43)",
        &[
            (
                "weight (lb)",
                &[solid("weight", Col::Truth(|x| x.weight_lb))],
            ),
            ("x_cg (ft)", &[solid("x_cg", Col::Truth(|x| x.x_cg_ft))]),
            (
                "inertia (slug ft^2)",
                &[
                    ("Ixx", Col::Truth(|x| x.ixx_slug_ft2), 0, false),
                    ("Iyy", Col::Truth(|x| x.iyy_slug_ft2), 1, false),
                    ("Izz", Col::Truth(|x| x.izz_slug_ft2), 2, false),
                ],
            ),
            (
                "thrust (lbf)",
                &[solid("thrust", Col::Truth(|x| x.thrust_lbf))],
            ),
            (
                "fuel flow (lb/s)",
                &[solid("fuel flow", Col::Truth(|x| x.fuel_flow_lbps))],
            ),
        ],
    ),
];

/// Draws one time-history figure to `path`, a marker at each time of `markers`.
fn time_figure(
    path: &Path,
    title: &str,
    a: &Aligned,
    panels: &[PanelSpec],
    markers: &[f64],
) -> Result<(), String> {
    let cols: Vec<Vec<Vec<f64>>> = panels
        .iter()
        .map(|(_, lines)| lines.iter().map(|l| l.1.values(a)).collect())
        .collect();
    let drawn: Vec<Panel> = panels
        .iter()
        .zip(&cols)
        .map(|((ylabel, lines), ys)| Panel {
            ylabel,
            series: lines
                .iter()
                .zip(ys)
                .map(|(&(label, _, k, dashed), y)| Series {
                    label,
                    y,
                    color: PALETTE[k % PALETTE.len()],
                    dashed,
                })
                .collect(),
        })
        .collect();
    time_panels(path, title, &a.t_s, &drawn, markers)
}

/// Every figure of the run into `dir`; returns the file names written. `grid` is the gain
/// schedule that was flown (its nodes are drawn under the scheduling point's path).
pub(crate) fn draw_all(
    dir: &Path,
    scenario_name: &str,
    a: &Aligned,
    grid: Option<&Grid>,
    spectra: (&[SpecRow], &[SpecRow]),
    markers: &[f64],
) -> Result<Vec<String>, String> {
    crate::plot::register_font(None)?;
    let mut files = Vec::new();
    let mut emit = |name: &str| -> PathBuf {
        files.push(name.to_string());
        dir.join(name)
    };
    let title = |what: &str| format!("{scenario_name} — {what}");
    for (file, what, panels) in TIME_FIGURES {
        time_figure(&emit(file), &title(what), a, panels, markers)?;
    }
    if let Some(grid) = grid {
        if a.status.iter().any(|x| x.sched_mach != 0.0) {
            schedule_path(&emit("schedule_path.png"), &title, a, grid)?;
        }
    }
    for (name, rows, what) in [
        ("psd_outputs.png", spectra.0, "outputs (Figs. 45, 46)"),
        ("psd_surfaces.png", spectra.1, "surfaces (Figs. 47, 48)"),
    ] {
        spectra_figure(
            &emit(name),
            &title(&format!("power spectral density of the {what}")),
            rows,
        )?;
    }
    Ok(files)
}

/// Figure 44: the scheduling point's path through the Mach/weight/altitude grid.
fn schedule_path(
    path: &Path,
    title: &dyn Fn(&str) -> String,
    a: &Aligned,
    grid: &Grid,
) -> Result<(), String> {
    let s = &a.status;
    let pairs = |f: fn(&bus_schema::ControllerStatus) -> (f64, f64)| -> Vec<(f64, f64)> {
        s.iter().map(f).collect()
    };
    let cross = |xs: &[f64], ys: &[f64]| {
        xs.iter()
            .flat_map(|x| ys.iter().map(move |y| (*x, *y)))
            .collect::<Vec<_>>()
    };
    path_panels(
        path,
        &title("scheduling point through the Mach/weight/altitude grid (Fig. 44)"),
        &[
            (
                "Mach".into(),
                "altitude (ft)".into(),
                cross(&grid.mach, &grid.alt_ft),
                pairs(|x| (x.sched_mach, x.sched_alt_ft)),
            ),
            (
                "Mach".into(),
                "weight (lb)".into(),
                cross(&grid.mach, &grid.weight_lb),
                pairs(|x| (x.sched_mach, x.sched_weight_lb)),
            ),
            (
                "weight (lb)".into(),
                "altitude (ft)".into(),
                cross(&grid.weight_lb, &grid.alt_ft),
                pairs(|x| (x.sched_weight_lb, x.sched_alt_ft)),
            ),
        ],
    )
}

/// Figures 45-48: spectra, this run against its nominal twin.
fn spectra_figure(path: &Path, title: &str, rows: &[SpecRow]) -> Result<(), String> {
    let panels: Vec<(String, Vec<Spectrum>)> = rows
        .iter()
        .map(|(sig, p, pn)| {
            let mut v = vec![Spectrum {
                label: if pn.is_some() { "this run" } else { "run" },
                f_hz: &p.f_hz,
                psd: &p.psd,
                color: PALETTE[1],
            }];
            if let Some(q) = pn {
                v.push(Spectrum {
                    label: "nominal",
                    f_hz: &q.f_hz,
                    psd: &q.psd,
                    color: PALETTE[0],
                });
            }
            (format!("PSD {sig}^2/Hz"), v)
        })
        .collect();
    spectra_panels(path, title, &panels)
}
