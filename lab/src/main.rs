//! `millstone`: run scenarios, sweeps, master curves and predictions; diagnose measured data.

use clap::{Parser, Subcommand};
use millstone_lab::run::{run, RunOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "millstone", version, about = "DEM of a high-energy ball mill: where the mechanical energy goes")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scenario (settle, then drive) and write results.json, series.csv and plots.
    Run {
        /// Scenario TOML (optional with --resume: the checkpoint holds its scenario).
        scenario: Option<PathBuf>,
        /// Continue a run from a checkpoint, bit for bit.
        #[arg(long)]
        resume: Option<PathBuf>,
        /// Write a checkpoint every T seconds of simulated time (atomically).
        #[arg(long, value_name = "T")]
        checkpoint_every: Option<f64>,
        /// Output folder (default out/<scenario name>; with --resume the checkpoint's folder).
        /// A folder that holds a run (results.json, series.csv or checkpoint.bin) is refused.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace the run the output folder holds.
        #[arg(long)]
        force: bool,
        /// Write ParaView (legacy VTK) files of balls and jar into DIR.
        #[arg(long, value_name = "DIR")]
        vtk: Option<PathBuf>,
        /// Steps between VTK frames (at least 1; the run says how much it will write first).
        #[arg(long, default_value_t = 10_000)]
        vtk_every: u64,
        /// Run N independent packings (seeds seed, seed+1, …) in parallel, each in
        /// OUT/seed-<seed>/, and pool them: values the means, intervals across the seeds.
        #[arg(long, value_name = "N")]
        seeds: Option<usize>,
        /// Parallel runs with --seeds (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Write every finished collision (kind, balls, start, duration, impact normal and
        /// tangential speed, E_n, E_t, sliding, rolling) into FILE as CSV; not with --resume.
        #[arg(long, value_name = "FILE")]
        collisions: Option<PathBuf>,
        /// No progress bar or summary.
        #[arg(long)]
        quiet: bool,
    },
    /// Run a sweep's cases in parallel (skipping finished ones), or emit it for Slurm, or
    /// estimate its wall time.
    Sweep {
        /// Sweep TOML (base scenario + grid).
        file: PathBuf,
        /// Sweep folder (default: the sweep file's output.dir, else out/<name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Parallel workers (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Write a Slurm job array into DIR instead of running: `--emit slurm DIR`.
        #[arg(long, num_args = 2, value_names = ["KIND", "DIR"])]
        emit: Option<Vec<String>>,
        /// Estimate the wall time of the sweep at its durations instead of running it.
        #[arg(long)]
        estimate: bool,
        /// No progress display; only the final line.
        #[arg(long)]
        quiet: bool,
    },
    /// Run case INDEX of a prepared sweep folder (what each Slurm array task runs).
    #[command(hide = true)]
    RunCase { dir: PathBuf, index: usize },
    /// Gather the results of a sweep folder into collected.json and collected.csv.
    Collect {
        /// Sweep folder (written by `sweep --emit slurm DIR` or `sweep`).
        dir: PathBuf,
    },
    /// Master curves (Figs. 11, 12, 14) of a sweep folder: tables, faer fits and plots.
    Master {
        /// Sweep folder with finished cases (collected.json is made if missing).
        sweep_dir: PathBuf,
        /// Output folder (default SWEEP_DIR/master).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Keep cases whose window never became stationary in the means and fits (they are
        /// left out by default; either way listed in master.md and drawn as crosses).
        #[arg(long)]
        include_unsettled: bool,
    },
    /// Solve for the rpm (or density, amplitude) that keeps the mean energies per collision of a
    /// reference condition under a change (Section 3.4).
    #[command(allow_negative_numbers = true)]
    Predict {
        /// The reference scenario.
        reference: PathBuf,
        /// New ball diameter [m].
        #[arg(long)]
        diameter_m: Option<f64>,
        /// New ball density [kg/m³] (or solved for with --solve density).
        #[arg(long)]
        density_kg_m3: Option<f64>,
        /// New orbit amplitude [m] (or solved for with --solve amplitude).
        #[arg(long)]
        amplitude_m: Option<f64>,
        /// New fill ratio (needs --master).
        #[arg(long)]
        fill_ratio: Option<f64>,
        /// rpm (default), density or amplitude.
        #[arg(long)]
        solve: Option<String>,
        /// Master-curve folder (needed when the fill ratio changes).
        #[arg(long)]
        master: Option<PathBuf>,
        /// Simulate reference and prediction and compare what they achieve.
        #[arg(long)]
        verify: bool,
        /// Driven time of the verification runs [s] (default: the reference's).
        #[arg(long)]
        drive_s: Option<f64>,
        /// Output folder for the verification and the predicted scenario (default out/predict).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write the prediction as JSON.
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// Run a reduced version of the paper's study (the full one with --full) and write a Markdown
    /// report beside the paper's numbers; or, with --from, the point-by-point report of finished
    /// Table-4 sweeps.
    Reproduce {
        /// The paper's whole study: Table 4 × {10, 5 mm} × {600, 1200 rpm} × both sets, 5 s + 15 s.
        #[arg(long)]
        full: bool,
        /// Output folder (default out/reproduce, or out/reproduce-full; required with --from).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Instead of running a study: a finished Table-4 sweep in the paper's jar
        /// (launch_configs/table4_paper.toml), turned into the paper's statements point by
        /// point (REPORT.md, collected.*, master/ in --out; the sweep is only read).
        #[arg(long, value_name = "PAPER_JAR_SWEEP_DIR", conflicts_with_all = ["full", "attribute", "attribute_from"])]
        from: Option<PathBuf>,
        /// With --from: the same sweep in the analytic jar (launch_configs/table4.toml), as a
        /// second column.
        #[arg(long, value_name = "ANALYTIC_SWEEP_DIR", requires = "from")]
        analytic: Option<PathBuf>,
        /// With --from: keep cases that are not stationary in the verdicts and master curves.
        #[arg(long, requires = "from")]
        include_unsettled: bool,
        /// With --from: report on sweeps with unfinished cases (the report is marked partial).
        #[arg(long, requires = "from")]
        partial: bool,
        /// Parallel cases (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// No progress display.
        #[arg(long)]
        quiet: bool,
        /// Instead of the study: the attribution of the reference case's differences from the
        /// paper to our choices (each contact convention, LIGGGHTS' preset, the shipped mesh wall
        /// and its collision-counting rule), each effect with its 95 % interval over seeds; writes ATTRIBUTION.md and
        /// attribution.json in the output folder (default out/reproduce-attribute).
        #[arg(long)]
        attribute: bool,
        /// Seeds of each variant in the attribution (at least 2).
        #[arg(long, default_value_t = 4)]
        attribute_seeds: usize,
        /// Settling and driven time of each attribution run [s].
        #[arg(long, default_value_t = 0.3)]
        attribute_settle_s: f64,
        #[arg(long, default_value_t = 2.0)]
        attribute_drive_s: f64,
        /// Instead of running the attribution: write ATTRIBUTION.md again from a finished study's
        /// attribution.json into --out (refused if --out holds an ATTRIBUTION.md).
        #[arg(long, value_name = "ATTRIBUTION_JSON")]
        attribute_from: Option<PathBuf>,
    },
    /// Start the processes of a launch file (bridge, controller, …) and stop them all on Ctrl-C,
    /// for users without ROS 2's launch system. Needs a build with `--features launch`; the
    /// bridge's `millstone-launch FILE` does the same.
    Launch {
        /// Launch file (TOML), e.g. launch_configs/closed_loop.toml.
        file: PathBuf,
    },
    /// Compare measured calibration-rig data with the model, name what it misses, fit the
    /// extension and report the gain.
    Diagnose(millstone_lab::diagnose::DiagnoseArgs),
    /// Write the scenario's paper's jar (`[jar] shape = "paper"`) as an ASCII STL that reads back
    /// bit for bit (for other codes, ParaView, or `[jar] mesh_file`); an existing file is kept.
    JarStl {
        /// Scenario TOML with `[jar] shape = "paper"` (and optionally facets_per_semicircle).
        scenario: PathBuf,
        /// The STL to write (refused if it exists).
        out: PathBuf,
    },
}

fn main() -> ExitCode {
    use clap::{CommandFactory, FromArgMatches};
    use millstone_kernel::simd;
    // The SIMD path of every world of this process: the CPU's best, or MILLSTONE_SIMD's.
    let forced = std::env::var(simd::ENV).ok();
    let path = match simd::select_from_env_value(forced.as_deref()) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("millstone: error: {}={}: {e}", simd::ENV, forced.unwrap_or_default());
            return ExitCode::from(2);
        }
    };
    let version: &'static str = format!("{}, SIMD path {}", env!("CARGO_PKG_VERSION"), simd::describe(path)).leak();
    let cli = match Cli::from_arg_matches(&Cli::command().version(version).get_matches()) {
        Ok(c) => c,
        Err(e) => e.exit(),
    };
    if let Err(e) = millstone_lab::interrupt::install() {
        eprintln!("millstone: warning: Ctrl-C and SIGTERM will not checkpoint ({e})");
    }
    // Lab worlds are ~10 MB values: run on a thread with a large stack.
    millstone_lab::sim::with_big_stack(move || match execute(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(millstone_lab::LabError::Interrupted { checkpoints }) => {
            // sweep, reproduce, predict --verify, --seeds: the same command continues.
            eprintln!("millstone: {}", millstone_lab::LabError::Interrupted { checkpoints });
            eprintln!("resume with: {}", millstone_lab::interrupt::same_command());
            ExitCode::from(millstone_lab::interrupt::exit_code())
        }
        Err(e) => {
            eprintln!("millstone: error: {e}");
            ExitCode::FAILURE
        }
    })
}

/// What `millstone run` prints when Ctrl-C or SIGTERM stopped it: where it stopped, the
/// checkpoint, and the command that continues it (the options that shape the rest of the run
/// repeated).
fn interrupted_run(o: &millstone_lab::run::Outcome, checkpoint: &std::path::Path, scenario: Option<&std::path::Path>, opts: &RunOptions) -> String {
    use millstone_lab::interrupt::shell_quote;
    let q = |p: &std::path::Path| shell_quote(p);
    let mut cmd = String::from("millstone run");
    // A scenario given with --resume (a longer drive) is given again.
    if let (Some(s), Some(_)) = (scenario, &opts.resume) {
        cmd += &format!(" {}", q(s));
    }
    cmd += &format!(" --resume {}", q(checkpoint));
    if let Some(t) = opts.checkpoint_every_s {
        cmd += &format!(" --checkpoint-every {t}");
    }
    if let Some(v) = &opts.vtk {
        cmd += &format!(" --vtk {} --vtk-every {}", q(v), opts.vtk_every);
    }
    if opts.quiet {
        cmd += " --quiet";
    }
    format!(
        "millstone: {} at t = {:.6} s (step {} of {}): checkpoint written to {}\nresume with: {cmd}",
        millstone_lab::interrupt::signal_name(),
        o.time_s,
        o.steps,
        o.total_steps,
        checkpoint.display()
    )
}

fn execute(cli: Cli) -> Result<(), millstone_lab::LabError> {
    match cli.command {
        Command::Run { scenario, resume, checkpoint_every, out, force, vtk, vtk_every, seeds, jobs, collisions, quiet } => {
            if let Some(t) = checkpoint_every {
                if !(t.is_finite() && t > 0.0) {
                    return Err(millstone_lab::LabError::Other(format!("--checkpoint-every {t}: expected a positive number of seconds")));
                }
            }
            if vtk_every == 0 {
                return Err(millstone_lab::LabError::Other("--vtk-every 0: expected at least 1 step between frames".into()));
            }
            let opts = RunOptions { checkpoint_every_s: checkpoint_every, resume, out, force, vtk, vtk_every, quiet, collisions, ..RunOptions::default() };
            match seeds {
                Some(n) => {
                    let path = scenario.ok_or_else(|| millstone_lab::LabError::Other("--seeds needs a scenario file".into()))?;
                    if opts.resume.is_some() || opts.vtk.is_some() || opts.collisions.is_some() {
                        return Err(millstone_lab::LabError::Other("--seeds: not with --resume, --vtk or --collisions (run one seed for those)".into()));
                    }
                    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
                    millstone_lab::run::run_seeds(&path, n, jobs, &opts)?;
                }
                None => {
                    let o = run(scenario.as_deref(), &opts)?;
                    if let Some(ck) = &o.interrupted {
                        eprintln!("{}", interrupted_run(&o, ck, scenario.as_deref(), &opts));
                        if opts.collisions.is_some() {
                            eprintln!("millstone: note: --collisions is not continued by a resume; its partial file was removed");
                        }
                        // Everything is written: end with the signal's code, as a shell expects.
                        std::process::exit(millstone_lab::interrupt::exit_code() as i32);
                    }
                }
            }
            Ok(())
        }
        Command::Diagnose(args) => millstone_lab::diagnose::main(&args),
        Command::JarStl { scenario, out } => {
            let s = millstone_lab::Scenario::load(&scenario)?;
            let text = millstone_lab::mesh::paper_jar_stl(&s, &scenario)?;
            if out.exists() {
                return Err(millstone_lab::LabError::Other(format!("{}: exists; not overwritten (remove it or choose another name)", out.display())));
            }
            millstone_lab::fsutil::write_atomic(&out, text.as_bytes())?;
            println!("wrote {}: the paper's jar, {} facets per semicircle", out.display(), millstone_lab::mesh::paper_facets(&s));
            Ok(())
        }
        Command::Launch { file } => launch(&file),
        Command::Sweep { file, out, jobs, emit, estimate, quiet } => {
            use millstone_lab::sweep;
            let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
            if estimate {
                print!("{}", sweep::estimate(&file, jobs)?);
                return Ok(());
            }
            match emit.as_deref() {
                Some([kind, dir]) if kind == "slurm" => {
                    let dir = PathBuf::from(dir);
                    let m = sweep::prepare(&file, &dir)?;
                    let job = sweep::emit_slurm(&dir, &m)?;
                    println!("{} cases; submit with: sbatch {}", m.cases.len(), job.display());
                    println!("then gather with: millstone collect {}", dir.display());
                    Ok(())
                }
                Some([kind, _]) => Err(millstone_lab::LabError::Other(format!("--emit {kind}: only `slurm` is supported"))),
                Some(_) => unreachable!("clap takes two values"),
                None => {
                    let dir = match out {
                        Some(d) => d,
                        None => sweep::SweepFile::load(&file)?.dir(),
                    };
                    let m = sweep::prepare(&file, &dir)?;
                    let ran = sweep::run_local(&dir, &m, jobs, quiet)?;
                    let c = sweep::collect(&dir)?;
                    println!(
                        "sweep {}: ran {ran} case(s), {} of {} finished{}; collected in {}",
                        m.name,
                        c.cases.len(),
                        m.cases.len(),
                        sweep::unsettled_note(&c.unsettled),
                        dir.join("collected.json").display()
                    );
                    Ok(())
                }
            }
        }
        Command::RunCase { dir, index } => {
            let m = millstone_lab::sweep::load_manifest(&dir)?;
            let r = millstone_lab::sweep::run_case(&dir, &m, index, None)?;
            println!("case {index} ({}): done, {} collisions", r.scenario, r.collisions.all.count);
            Ok(())
        }
        Command::Master { sweep_dir, out, include_unsettled } => {
            let c = match std::fs::read_to_string(sweep_dir.join("collected.json")) {
                Ok(t) => serde_json::from_str(&t).map_err(|e| millstone_lab::LabError::Invalid {
                    file: sweep_dir.join("collected.json"),
                    key: "collected".into(),
                    value: e.to_string(),
                    expected: "collected.json written by `millstone collect`".into(),
                })?,
                Err(_) => millstone_lab::sweep::collect(&sweep_dir)?,
            };
            let m = millstone_lab::master::build(&c, include_unsettled);
            let out = out.unwrap_or_else(|| sweep_dir.join("master"));
            millstone_lab::master::write(&out, &m)?;
            println!("{}", m.note);
            print!("{}", std::fs::read_to_string(out.join("master.md")).unwrap_or_default());
            println!("wrote {}", out.display());
            Ok(())
        }
        Command::Predict { reference, diameter_m, density_kg_m3, amplitude_m, fill_ratio, solve, master, verify, drive_s, out, json } => {
            use millstone_lab::predict;
            let s = millstone_lab::Scenario::load(&reference)?;
            let m = match &master {
                Some(d) => Some(millstone_lab::master::load(d)?),
                None => None,
            };
            let change = predict::Change { diameter_m, density_kg_m3, amplitude_m, fill_ratio, solve };
            let what = change.describe();
            let (mut p, scenario) = predict::predict(&s, &change, m.as_ref())?;
            let out = out.unwrap_or_else(|| PathBuf::from("out/predict"));
            // Errors in the predicted scenario come from the command line's change.
            scenario.validate(std::path::Path::new(&format!("the predicted scenario ({} with {what})", reference.display())))?;
            let target = out.join("predicted_scenario.toml");
            let text = scenario.to_toml();
            if let Ok(old) = std::fs::read_to_string(&target) {
                if old != text {
                    eprintln!("millstone: note: replacing the earlier prediction in {} (pass --out DIR to keep it)", target.display());
                }
            }
            millstone_lab::fsutil::write_atomic(&target, text.as_bytes())?;
            if verify {
                p.verification = Some(predict::verify(&s, &scenario, &out, drive_s)?);
            }
            print!("{}", predict::report(&p));
            println!("predicted scenario: {}", out.join("predicted_scenario.toml").display());
            if let Some(j) = json {
                let text = serde_json::to_string_pretty(&p).map_err(|e| millstone_lab::LabError::Other(e.to_string()))?;
                millstone_lab::fsutil::write_atomic(&j, text.as_bytes())?;
            }
            Ok(())
        }
        Command::Reproduce { full, out, from, analytic, include_unsettled, partial, jobs, quiet, attribute, attribute_seeds, attribute_settle_s, attribute_drive_s, attribute_from } => {
            use millstone_lab::reproduce;
            if let Some(paper_jar) = from {
                let out = out.ok_or_else(|| millstone_lab::LabError::Other("--from needs --out DIR (a new folder for the report)".into()))?;
                let req = millstone_lab::paper_report::Request { paper_jar, analytic_jar: analytic, out, include_unsettled, partial };
                millstone_lab::paper_report::run(&req)?;
                println!("wrote {} (collected tables and master curves beside it)", req.out.join("REPORT.md").display());
                return Ok(());
            }
            let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
            if let Some(json) = attribute_from {
                let out = out.ok_or_else(|| millstone_lab::LabError::Other("--attribute-from needs --out (the folder for ATTRIBUTION.md)".into()))?;
                let path = millstone_lab::attribute::report_from(&json, &out)?;
                println!("wrote {}", path.display());
                return Ok(());
            }
            if attribute {
                let out = out.unwrap_or_else(|| PathBuf::from("out/reproduce-attribute"));
                let text = millstone_lab::attribute::attribute(&out, attribute_seeds, attribute_settle_s, attribute_drive_s, jobs, quiet)?;
                print!("{text}");
                println!("\nwrote {} and {}", out.join("ATTRIBUTION.md").display(), out.join("attribution.json").display());
                return Ok(());
            }
            let size = if full { reproduce::FULL } else { reproduce::REDUCED };
            let out = out.unwrap_or_else(|| PathBuf::from(if full { "out/reproduce-full" } else { "out/reproduce" }));
            let text = reproduce::reproduce(&out, size, jobs, quiet)?;
            print!("{text}");
            println!("\nwrote {}", out.join("REPORT.md").display());
            Ok(())
        }
        Command::Collect { dir } => {
            let c = millstone_lab::sweep::collect(&dir)?;
            println!("{}: {} case(s) collected{}, {} missing{}", dir.display(), c.cases.len(), millstone_lab::sweep::unsettled_note(&c.unsettled), c.missing.len(),
                if c.missing.is_empty() { String::new() } else { format!(": {}", c.missing.join(", ")) });
            if c.missing.is_empty() { Ok(()) } else { Err(millstone_lab::LabError::Other(format!("{} case(s) have no results yet", c.missing.len()))) }
        }
    }
}

#[cfg(feature = "launch")]
fn launch(file: &std::path::Path) -> Result<(), millstone_lab::LabError> {
    let outcome = millstone_bridge::launch::run(file).map_err(|e| millstone_lab::LabError::Other(format!("{}: {e}", file.display())))?;
    let code = outcome.exit_code();
    if code == 0 { Ok(()) } else { Err(millstone_lab::LabError::Other(format!("launch {}: a process failed (exit code {code})", file.display()))) }
}

/// Without the `launch` feature the ROS 2 / iceoryx2 stack is not built in: say where the
/// launcher is.
#[cfg(not(feature = "launch"))]
fn launch(file: &std::path::Path) -> Result<(), millstone_lab::LabError> {
    Err(millstone_lab::LabError::Other(format!(
        "launch {}: this millstone is built without the ROS 2 / iceoryx2 stack; run the bridge's launcher \
         `cargo run --release -p millstone-bridge --bin millstone-launch -- {}` \
         (or build millstone with `--features launch`)",
        file.display(),
        file.display()
    )))
}
