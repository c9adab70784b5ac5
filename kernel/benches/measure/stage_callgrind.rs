//! Instructions per stage of the step under callgrind (load-independent, unlike time): the
//! driven bench case CASE for STEPS steps, with callgrind collecting only while stage STAGE
//! runs (a client request toggles collection as the step enters and leaves it). All the
//! stages of a path are inlined into one function, so callgrind's own per-function totals
//! cannot separate them.
//!
//! Usage: `tools/stage-callgrind/run.sh CASES STEPS` runs it for every stage, or by hand:
//! `valgrind --tool=callgrind --collect-atstart=no --callgrind-out-file=F \
//!   target/release/examples/stage_callgrind CASE STEPS STAGE` (STAGE: a `Stage::name` with
//! `-` for spaces, or `step` for the whole step), then `grep ^totals: F` / STEPS.
//! `MILLSTONE_SIMD` picks the path.
#[path = "../common/mod.rs"]
mod common;
#[path = "../common/callgrind.rs"]
mod callgrind;
use callgrind::toggle_collect;
use millstone_kernel::profile::{Stage, StageTimer};

/// Collects while `target` runs (`None`: the whole step).
struct Toggle {
    target: Option<Stage>,
    on: bool,
}

impl Toggle {
    #[inline(always)]
    fn set(&mut self, on: bool) {
        if on != self.on {
            toggle_collect();
            self.on = on;
        }
    }
}

impl StageTimer for Toggle {
    #[inline(always)]
    fn enter(&mut self, stage: Stage) {
        self.set(self.target.is_none_or(|t| t == stage));
    }
    #[inline(always)]
    fn exit(&mut self) {
        self.set(false);
    }
}

fn main() {
    std::thread::Builder::new()
        .stack_size(512 << 20)
        .spawn(|| {
            let args: Vec<String> = std::env::args().collect();
            let tag = args.get(1).map(String::as_str).unwrap_or("b");
            let steps: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1000);
            let stage = args.get(3).map(String::as_str).unwrap_or("step");
            let target = match stage {
                "step" => None,
                s => match Stage::ALL.into_iter().find(|st| st.name().replace(' ', "-") == s) {
                    Some(st) => Some(st),
                    None => {
                        eprintln!("stage_callgrind: unknown stage {s:?}");
                        std::process::exit(2);
                    }
                },
            };
            let mesh = args.get(4).is_some_and(|a| a == "mesh");
            let case = common::case_by_tag(tag).expect("case a, b, c, lc or d");
            let mut w = if mesh { common::driven_mesh_cached(case, tag) } else { common::driven_cached(case, tag) };
            let mut t = Toggle { target, on: false };
            for _ in 0..steps {
                w.step_timed(&mut t).unwrap();
            }
            eprintln!("{tag} {stage} {}: {} steps", w.simd_path(), steps);
        })
        .unwrap()
        .join()
        .unwrap();
}
