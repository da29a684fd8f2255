//! The randomized campaign of issue 18 against the stored SLICOT references: the result table
//! by class (solved, gamma agreement, time per synthesis against slycot's on the same plants).
//!
//! ```text
//! cargo bench -p controller --bench synthesis_campaign                   # table, all plants
//! cargo bench -p controller --bench synthesis_campaign -- --stride 10    # every tenth plant
//! cargo bench -p controller --bench synthesis_campaign -- --export FILE  # write the plants
//! ```
//!
//! Our time per plant is the median of `--runs` (default 5) cold `hinfsyn` calls with the
//! default options (rtol 1e-3, back-off 1.001, no verification), the same work as slycot's
//! time in the references (an SB10AD job=4 bisection to rtol 1e-3 plus the controller).

use controller::synthesis::campaign::{
    campaign, campaign_json, campaign_plant, evaluate, load_references, summary_table, Verdict,
    CAMPAIGN_SEED, CAMPAIGN_SIZE,
};
use controller::synthesis::{hinfsyn, HinfOptions};
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1).cloned())
    };
    if let Some(path) = value("--export") {
        let plants = campaign(CAMPAIGN_SEED, CAMPAIGN_SIZE);
        let text = serde_json::to_string(&campaign_json(CAMPAIGN_SEED, &plants)).unwrap();
        std::fs::write(&path, text + "\n").unwrap();
        eprintln!("wrote {} plants to {path}", plants.len());
        return;
    }
    let stride: usize = value("--stride").map_or(1, |s| s.parse().expect("--stride N"));
    let runs: usize = value("--runs").map_or(5, |s| s.parse().expect("--runs N"));
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/campaign");
    let (seed, _, refs) = load_references(&dir.join("refs.json")).expect("stored references");
    assert_eq!(seed, CAMPAIGN_SEED);
    let t0 = Instant::now();
    let mut evals = Vec::new();
    for r in refs.iter().filter(|r| r.index % stride == 0) {
        let p = campaign_plant(CAMPAIGN_SEED, r.index);
        let mut e = evaluate(&p, r);
        if e.gamma.is_some() {
            let gp = p.case.generalized_plant().unwrap();
            let mut ts: Vec<f64> = (0..runs)
                .map(|_| {
                    let t = Instant::now();
                    let _ = std::hint::black_box(hinfsyn(
                        &gp.p,
                        gp.nmeas,
                        gp.ncon,
                        &HinfOptions::default(),
                    ));
                    t.elapsed().as_secs_f64()
                })
                .collect();
            ts.sort_by(f64::total_cmp);
            e.seconds = ts[ts.len() / 2];
        }
        if let Verdict::Failed(why) = &e.verdict {
            println!("FAILED plant {} ({}): {why}", e.index, e.class.name());
        }
        evals.push(e);
    }
    println!(
        "campaign seed {CAMPAIGN_SEED:#x}: {} plants (stride {stride}), {runs} timed runs each, {:.1} s\n",
        evals.len(),
        t0.elapsed().as_secs_f64()
    );
    println!("{}", summary_table(&evals, &refs));
}
