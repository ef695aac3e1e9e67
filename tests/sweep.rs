//! Robustness sweeps end to end: planning is deterministic, bad sweep files are one-line
//! errors naming the key, run-one is idempotent and survives being killed, the local backend
//! and a real single-node Slurm cluster give the same results, and the generated job files
//! are what the engines expect.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;
use common::{scorbot, scratch};
use scorbot_sim::report::figures;
use scorbot_sim::sweep::{SweepDir, VariantResult};

/// A sweep of 20 short variants on the ideal plant (Fig. 8's part), with a random and a grid
/// perturbation, written into `dir` with its base scenario.
/// Width and height of the PNG at `path`, px.
fn png_size(path: &Path) -> (u32, u32) {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (reader.info().width, reader.info().height)
}

fn small_sweep(dir: &Path) -> PathBuf {
    let base = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fig08_path.toml"),
    )
    .unwrap()
    .replace("kind = \"rapier\"", "kind = \"ideal\"");
    std::fs::write(dir.join("base.toml"), base).unwrap();
    let sweep = dir.join("small.toml");
    std::fs::write(
        &sweep,
        "name = \"small\"\nbase = \"base.toml\"\ncount = 20\nseed = 3\n\
         [[perturbation]]\nkey = \"plant.stiffness_n_per_mm\"\nscale = { uniform = [0.8, 1.2] }\n\
         [[perturbation]]\nkey = \"controller.feed.max_speed_mm_s\"\n\
         set = { grid = { from = 5.0, to = 20.0, steps = 4 } }\n\
         [pass]\nmax_force_rms_n = 0.05\n",
    )
    .unwrap();
    sweep
}

fn plan(sweep: &Path, out: &Path) {
    let output = scorbot(&[
        "sweep",
        "plan",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output));
}

fn text(output: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    )
}

/// Every variant's result without its wall-clock time (the one thing that differs between
/// identical runs).
fn results(dir: &Path) -> Vec<VariantResult> {
    let sweep = SweepDir::open(dir).unwrap();
    (0..sweep.variants.len())
        .map(|i| {
            let mut r = sweep
                .result(i)
                .unwrap_or_else(|| panic!("variant {i} has no result"));
            if let Some(m) = &mut r.metrics {
                m.wall_time_s = 0.0;
            }
            r
        })
        .collect()
}

#[test]
fn planning_is_deterministic_and_grids_go_through_their_values() {
    let dir = scratch("sweep_plan");
    let sweep = small_sweep(&dir);
    plan(&sweep, &dir.join("a"));
    plan(&sweep, &dir.join("b"));
    let a = std::fs::read_to_string(dir.join("a/manifest.jsonl")).unwrap();
    let b = std::fs::read_to_string(dir.join("b/manifest.jsonl")).unwrap();
    assert_eq!(a, b);
    let planned = SweepDir::open(&dir.join("a")).unwrap();
    assert_eq!(planned.variants.len(), 20);
    let feeds: Vec<f64> = planned
        .variants
        .iter()
        .map(|v| v.values["controller.feed.max_speed_mm_s"])
        .collect();
    assert_eq!(&feeds[..5], &[5.0, 10.0, 15.0, 20.0, 5.0]);
    for v in &planned.variants {
        let k = v.values["plant.stiffness_n_per_mm"];
        assert!((4.0..=6.0).contains(&k), "{k}");
        assert_eq!(v.scenario.plant.stiffness_n_per_mm, k);
        assert_eq!(v.scenario.name, format!("small_{}", v.index));
        // Its description says what it drew, not the base's settings as its own.
        let description = &v.scenario.description;
        assert!(
            description.starts_with(&format!("sweep small, variant {} of 20: ", v.index)),
            "{description}"
        );
        assert!(
            description.contains(&format!("plant.stiffness_n_per_mm = {k}")),
            "{description}"
        );
    }
    let seeds: std::collections::HashSet<u64> = planned.variants.iter().map(|v| v.seed).collect();
    assert_eq!(seeds.len(), 20, "every variant has its own seed");
    // Each variant is a scenario of its own that `run` takes.
    let scenario = dir.join("a/scenarios/7.toml");
    assert!(scorbot_sim::scenario::Scenario::load(&scenario).is_ok());
}

#[test]
fn bad_sweep_files_name_the_key() {
    let dir = scratch("sweep_bad");
    let sweep = small_sweep(&dir);
    let good = std::fs::read_to_string(&sweep).unwrap();
    let cases = [
        (
            "count_zero",
            good.replace("count = 20", "count = 0"),
            "count",
        ),
        (
            "two_rules",
            good.replace(
                "scale = { uniform",
                "set = { uniform = [1.0, 2.0] }\nscale = { uniform",
            ),
            "perturbation[0]",
        ),
        (
            "bad_uniform",
            good.replace("[0.8, 1.2]", "[1.2, 0.8]"),
            "perturbation[0].scale",
        ),
        (
            "out_of_range",
            good.replace("[0.8, 1.2]", "[0.8, 1000.0]"),
            "plant.stiffness_n_per_mm",
        ),
        (
            "no_such_element",
            good.replace("plant.stiffness_n_per_mm", "workpiece.origin_mm[5]"),
            "perturbation[0]: the base scenario has no number at `workpiece.origin_mm[5]`",
        ),
        (
            "unknown_key",
            good.replace("seed = 3", "sed = 3"),
            "unknown field `sed`",
        ),
        // A sweep file copied away from its base: the key, what it says, where it led.
        (
            "base_elsewhere",
            good.replace("base = \"base.toml\"", "base = \"../base.toml\""),
            "base: ../base.toml (relative to the sweep file's folder) is ",
        ),
    ];
    for (case, text_, needle) in cases {
        let file = dir.join(format!("{case}.toml"));
        std::fs::write(&file, text_).unwrap();
        let out = dir.join(format!("{case}_out"));
        let output = scorbot(&[
            "sweep",
            "plan",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{case}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{case}: {err}");
        assert!(err.contains(needle), "{case}: names {needle}: {err}");
        assert!(
            !out.join("manifest.jsonl").exists(),
            "{case}: nothing planned"
        );
    }
}

#[test]
fn run_one_takes_its_index_from_the_engine_and_skips_a_variant_done() {
    let dir = scratch("sweep_run_one");
    let sweep = small_sweep(&dir);
    let planned = dir.join("planned");
    plan(&sweep, &planned);
    for variable in ["SLURM_ARRAY_TASK_ID", "HQ_TASK_ID", "PBS_ARRAY_INDEX"] {
        let output = Command::new(env!("CARGO_BIN_EXE_scorbot-sim"))
            .args(["sweep", "run-one", planned.to_str().unwrap()])
            .env_remove("SLURM_ARRAY_TASK_ID")
            .env(variable, "4")
            .output()
            .unwrap();
        assert_eq!(output.status.code(), Some(0), "{}", text(&output));
    }
    let status = scorbot(&["sweep", "status", planned.to_str().unwrap()]);
    let listing = text(&status);
    assert!(
        listing.contains("done 1 "),
        "ran once, skipped twice: {listing}"
    );
    assert!(listing.contains("missing: 0-3,5-19"), "{listing}");
    let output = scorbot(&[
        "sweep",
        "run-one",
        planned.to_str().unwrap(),
        "--index",
        "20",
    ]);
    assert_eq!(output.status.code(), Some(2), "{}", text(&output));
}

/// Stops the test cluster however the test ends.
struct Cluster {
    dir: PathBuf,
    conf: String,
}

impl Cluster {
    fn start(dir: PathBuf) -> Self {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/slurm-cluster");
        let output = Command::new(&script)
            .args(["start", dir.to_str().unwrap()])
            .output()
            .expect("scripts/slurm-cluster runs");
        assert!(
            output.status.success(),
            "the Slurm test cluster did not start (run ./scripts/install-test-tools): {}",
            text(&output)
        );
        let conf = String::from_utf8_lossy(&output.stdout).trim().to_owned();
        Self { dir, conf }
    }

    fn sbatch(&self, args: &[&str]) -> Output {
        Command::new("timeout")
            .arg("120")
            .arg("sbatch")
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .output()
            .expect("sbatch runs")
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/slurm-cluster");
        let _ = Command::new(script)
            .args(["stop", self.dir.to_str().unwrap()])
            .output();
    }
}

/// The generated `slurm.sbatch` through a real Slurm (single node, loopback): every variant's
/// result equals the local backend's for the same index (runs are deterministic). Then a
/// task killed mid-run leaves no result, `sweep status` names it in array syntax, and
/// resubmitting exactly those indices finishes the sweep with the same results.
#[test]
fn a_sweep_through_real_slurm_equals_the_local_backend() {
    let dir = scratch("sweep_slurm");
    let sweep = small_sweep(&dir);
    let local = dir.join("local");
    let cluster_dir = dir.join("cluster");
    plan(&sweep, &local);
    plan(&sweep, &cluster_dir);
    let output = scorbot(&["sweep", "run", local.to_str().unwrap(), "--jobs", "2"]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output));
    let expected = results(&local);

    let cluster = Cluster::start(dir.join("slurm"));
    let output = cluster.sbatch(&["--wait", cluster_dir.join("slurm.sbatch").to_str().unwrap()]);
    assert!(output.status.success(), "sbatch --wait: {}", text(&output));
    assert_eq!(results(&cluster_dir), expected);

    // Tasks lost half-way: their results gone (one left as a half-written temporary file, one
    // killed mid-run), listed by status in array syntax, resubmitted from what it prints.
    let killed = dir.join("killed");
    plan(&sweep, &killed);
    let output = scorbot(&["sweep", "run", killed.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output));
    for index in [3, 7, 10, 11, 12] {
        std::fs::remove_file(killed.join(format!("results/{index}.json"))).unwrap();
    }
    std::fs::write(
        killed.join("results/.7.json.partial.json"),
        "{\"index\": 7, \"comp",
    )
    .unwrap();
    let mut task = Command::new(env!("CARGO_BIN_EXE_scorbot-sim"))
        .args(["sweep", "run-one", killed.to_str().unwrap(), "--index", "3"])
        .spawn()
        .unwrap();
    task.kill().ok();
    task.wait().ok();
    let finished_before_the_kill = killed.join("results/3.json").exists();
    let status = scorbot(&["sweep", "status", killed.to_str().unwrap()]);
    assert_eq!(status.status.code(), Some(1), "{}", text(&status));
    let listing = text(&status);
    let line = listing
        .lines()
        .find_map(|l| l.trim().strip_prefix("resubmit: sbatch --array="))
        .unwrap_or_else(|| panic!("status names the indices to resubmit: {listing}"));
    let array = line.split_whitespace().next().unwrap();
    let expected_array = if finished_before_the_kill {
        "7,10-12"
    } else {
        "3,7,10-12"
    };
    assert_eq!(array, expected_array, "{listing}");
    let output = cluster.sbatch(&[
        "--wait",
        &format!("--array={array}"),
        killed.join("slurm.sbatch").to_str().unwrap(),
    ]);
    assert!(output.status.success(), "resubmission: {}", text(&output));
    assert_eq!(results(&killed), expected);
    let status = scorbot(&["sweep", "status", killed.to_str().unwrap()]);
    assert_eq!(status.status.code(), Some(0), "{}", text(&status));
}

/// The job files, against golden copies: what `sbatch` and `hq job submit-file` take.
#[test]
fn the_job_files_are_the_golden_ones() {
    let exe = Path::new("/opt/scorbot/bin/scorbot-sim");
    let dir = Path::new("/data/sweeps/fig08");
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    assert_eq!(
        scorbot_sim::sweep::plan::hq_job("fig08_robustness", 1000, exe, dir),
        std::fs::read_to_string(golden.join("hq-job.toml")).unwrap()
    );
    assert_eq!(
        scorbot_sim::sweep::plan::slurm_script("fig08_robustness", 1000, exe, dir),
        std::fs::read_to_string(golden.join("slurm.sbatch")).unwrap()
    );
}

/// The report of a finished sweep: its counts agree with the results, and it writes its
/// table, JSON and figures.
#[test]
fn the_report_counts_what_the_results_say() {
    let dir = scratch("sweep_report");
    let sweep = small_sweep(&dir);
    let planned = dir.join("planned");
    plan(&sweep, &planned);
    let output = scorbot(&["sweep", "run", planned.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output));
    let output = scorbot(&["sweep", "report", planned.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output));
    let passed = results(&planned).iter().filter(|r| r.pass).count();
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(planned.join("report.json")).unwrap())
            .unwrap();
    assert_eq!(report["done"], 20);
    assert_eq!(report["passed"].as_u64(), Some(passed as u64));
    assert_eq!(report["worst"].as_array().map(Vec::len), Some(10));
    for file in ["report.md", "histograms.png", "sensitivity.png"] {
        assert!(planned.join(file).is_file(), "{file}");
    }
    // Four metrics, two perturbations: each figure's grid is sized to its panels.
    for (file, count) in [("histograms.png", 4), ("sensitivity.png", 2)] {
        let size = png_size(&planned.join(file));
        assert_eq!(size, figures::panels_size_px(count), "{file}");
        let (columns, rows) = (size.0 / figures::PANEL_SIZE_PX.0, count.div_ceil(2) as u32);
        assert!(columns * rows >= count as u32 && size.1 >= rows * figures::PANEL_SIZE_PX.1);
    }
    assert!(
        text(&output).contains("| force_rms_error_n |"),
        "{}",
        text(&output)
    );
}

/// The same sweep through a real HyperQueue server and worker (PyPI hyperqueue 0.27.0's
/// LocalCluster, driven by scripts/hq-sweep): each task takes its index from HQ_TASK_ID and
/// every result equals the local backend's.
#[test]
fn a_sweep_through_real_hyperqueue_equals_the_local_backend() {
    let dir = scratch("sweep_hq");
    let sweep = small_sweep(&dir);
    let local = dir.join("local");
    let hq = dir.join("hq");
    plan(&sweep, &local);
    plan(&sweep, &hq);
    let output = scorbot(&["sweep", "run", local.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output));
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/hq-sweep");
    let output = Command::new("timeout")
        .arg("120")
        .arg("python3")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_scorbot-sim"))
        .arg(&hq)
        .output()
        .expect("python3 runs");
    assert!(
        output.status.success(),
        "HyperQueue (run ./scripts/install-test-tools for hyperqueue==0.27.0): {}",
        text(&output)
    );
    assert_eq!(results(&hq), results(&local));
}

/// `[set]` changes every variant alike, `qualify = true` has each variant qualify its probe
/// first and believe it, and `sweep compare` puts the sweeps side by side: on the ideal plant
/// a probe believed 0.2 mm too large rebuilds the wall 0.2 mm off in every variant, and the
/// same variants qualified first rebuild it within 0.05 mm.
#[test]
fn set_and_qualify_change_every_variant_and_compare_puts_them_side_by_side() {
    let dir = scratch("sweep_qualify");
    let base = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fig08_path.toml"),
    )
    .unwrap()
    .replace("kind = \"rapier\"", "kind = \"ideal\"")
    .replace("[tool]\n", "[tool]\ncalibrated_radius_mm = 5.2\n")
        + "\n[qualification]\nring_gauge_diameter_mm = 40.0\ngauge_origin_mm = [440.0, 110.0]\n";
    std::fs::write(dir.join("base.toml"), base).unwrap();
    let sweep_file = |name: &str, extra: &str| {
        let file = dir.join(format!("{name}.toml"));
        std::fs::write(
            &file,
            format!(
                "name = \"{name}\"\nbase = \"base.toml\"\ncount = 4\nseed = 5\n{extra}\n\
                 [[perturbation]]\nkey = \"sensor.force_noise_n\"\nscale = {{ uniform = [0.5, 2.0] }}\n\
                 [pass]\nmax_path_away_mm = 0.05\n"
            ),
        )
        .unwrap();
        file
    };
    let believing = sweep_file(
        "believing",
        "[set]\n\"controller.feed.max_speed_mm_s\" = 20.0\n",
    );
    let qualified = sweep_file(
        "qualified",
        "qualify = true\n[set]\n\"controller.feed.max_speed_mm_s\" = 20.0\n",
    );
    let mut dirs = Vec::new();
    for file in [&believing, &qualified] {
        let planned = dir.join(file.file_stem().unwrap());
        plan(file, &planned);
        let scenario = std::fs::read_to_string(planned.join("scenarios/0.toml")).unwrap();
        assert!(
            scenario.contains("max_speed_mm_s = 20.0"),
            "[set] reaches the variant"
        );
        let output = scorbot(&["sweep", "run", planned.to_str().unwrap()]);
        assert_eq!(output.status.code(), Some(0), "{}", text(&output));
        dirs.push(planned);
    }
    let believing_results = results(&dirs[0]);
    let qualified_results = results(&dirs[1]);
    assert!(
        believing_results.iter().all(|r| !r.pass),
        "{believing_results:?}"
    );
    assert!(
        qualified_results.iter().all(|r| r.pass),
        "{qualified_results:?}"
    );
    let output = scorbot(&[
        "sweep",
        "compare",
        dirs[0].to_str().unwrap(),
        dirs[1].to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output));
    let table = text(&output);
    let believing_row = table
        .lines()
        .find(|l| l.starts_with("| believing |"))
        .unwrap();
    let qualified_row = table
        .lines()
        .find(|l| l.starts_with("| qualified |"))
        .unwrap();
    assert!(believing_row.contains("| 4 of 4 | 0 | 0.0 %"), "{table}");
    assert!(qualified_row.contains("| 4 of 4 | 4 | 100.0 %"), "{table}");
}

/// A variant whose run could not be made (here: a following-error trip as the arm settles)
/// is kept as such and skipped as done, until asked to run again: `run-one --retry-failed`,
/// the environment's `SCORBOT_SIM_RETRY_FAILED=1` (a job array's resubmission), or
/// `sweep run --retry-failed`; `status` says each way.
#[test]
fn a_variant_that_could_not_run_runs_again_when_asked() {
    let dir = scratch("sweep_retry");
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fig08_path.toml");
    let sweep = dir.join("tripping.toml");
    std::fs::write(
        &sweep,
        format!(
            "name = \"tripping\"\nbase = {base:?}\ncount = 2\nseed = 1\n[set]\n\
             \"drive.servo_bandwidth_hz\" = [1.0, 1.0, 1.0, 1.0, 1.0]\n\
             \"drive.following_error_trip_deg\" = [0.001, 0.001, 0.001, 0.001, 0.001]\n"
        ),
    )
    .unwrap();
    let planned = dir.join("planned");
    plan(&sweep, &planned);
    let folder = planned.to_str().unwrap();
    let run_one = |extra: &[&str], retry_variable: bool| {
        let mut command = Command::new(env!("CARGO_BIN_EXE_scorbot-sim"));
        command
            .args(["sweep", "run-one", folder, "--index", "0"])
            .args(extra)
            .env_remove("SLURM_ARRAY_TASK_ID")
            .env_remove("SCORBOT_SIM_RETRY_FAILED");
        if retry_variable {
            command.env("SCORBOT_SIM_RETRY_FAILED", "1");
        }
        let output = command.output().unwrap();
        assert_eq!(output.status.code(), Some(1), "{}", text(&output));
        text(&output)
    };
    assert!(run_one(&[], false).contains("variant 0: could not run\n"));
    assert!(run_one(&[], false).contains("could not run (already done)"));
    assert!(run_one(&["--retry-failed"], false).contains("variant 0: could not run\n"));
    assert!(run_one(&[], true).contains("variant 0: could not run\n"));
    let status = text(&scorbot(&["sweep", "status", folder]));
    assert!(status.contains("could not run: 0"), "{status}");
    assert!(status.contains("resubmit: sbatch --array=1 "), "{status}");
    assert!(
        status.contains(&format!("sweep run {folder} --retry-failed"))
            && status.contains("sbatch --array=0 --export=ALL,SCORBOT_SIM_RETRY_FAILED=1"),
        "{status}"
    );
    let result = |index: usize| {
        std::fs::read_to_string(planned.join(format!("results/{index}.json"))).unwrap()
    };
    let before = result(0);
    let run = scorbot(&["sweep", "run", folder, "--jobs", "1"]);
    assert_eq!(run.status.code(), Some(1), "{}", text(&run));
    assert!(result(1).contains("following error"), "{}", result(1));
    std::fs::write(
        planned.join("results/0.json"),
        before.replace("following", "FOLLOWING"),
    )
    .unwrap();
    scorbot(&["sweep", "run", folder, "--jobs", "1"]);
    assert!(
        result(0).contains("FOLLOWING"),
        "sweep run left a failed variant be"
    );
    scorbot(&["sweep", "run", folder, "--jobs", "1", "--retry-failed"]);
    assert!(
        result(0).contains("following error"),
        "--retry-failed ran it again"
    );
}
