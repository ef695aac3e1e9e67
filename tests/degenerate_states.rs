//! Every subcommand against the state a real user leaves behind: a sweep planned but not
//! run, half run, with a truncated manifest, a result file cut in half, its results folder
//! deleted; an empty scenario folder, a folder of only bad files; a trace of one row; a
//! server no controller talks to; a viewer asked for where no display is. Each case must end within its time bound, with its
//! documented exit code (docs/exit-codes.md), no panic, at most one line on stderr, nothing
//! already written lost and no half-written file left behind. A new subcommand joins the
//! matrix when it is added.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{FIG08_OUTPUTS, ideal_fig08_sweep, scratch};

/// How long any one case may take; every case here ends in seconds.
const CASE_LIMIT: Duration = Duration::from_secs(120);

/// The root of the repository.
fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// One case of the matrix: a state made in `dir`, a command run in it, what must come out.
struct Case {
    /// What the case is, for failure messages.
    name: &'static str,
    /// The arguments to `scorbot-sim`.
    args: Vec<String>,
    /// The documented exit code.
    code: i32,
    /// Words stderr must hold (its one line), if any.
    says: &'static [&'static str],
    /// Files (relative to the case's folder) the command may rewrite; every other file
    /// there before must be there after, unchanged.
    rewrites: &'static [&'static str],
}

/// Runs `args` in `dir`, killing it past [`CASE_LIMIT`]; `None` if it had to be killed.
fn run_bounded(dir: &Path, args: &[String]) -> Option<Output> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_scorbot-sim"))
        .args(args)
        .current_dir(dir)
        // As on a server or in CI: no display for a viewer to open a window on.
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    let until = Instant::now() + CASE_LIMIT;
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > until {
            child.kill().ok();
            child.wait().ok();
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Some(child.wait_with_output().unwrap())
}

/// Every file below `dir` with its bytes, by path relative to `dir`.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut files = BTreeMap::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(folder) = stack.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let bytes = std::fs::read(&path).unwrap();
                files.insert(path.strip_prefix(dir).unwrap().to_owned(), bytes);
            }
        }
    }
    files
}

/// Runs `case` in `dir` and checks everything the harness promises.
fn check(dir: &Path, case: &Case) {
    check_output(dir, case);
}

/// [`check`], returning what the command printed on stdout.
fn check_output(dir: &Path, case: &Case) -> String {
    let before = snapshot(dir);
    let output = run_bounded(dir, &case.args)
        .unwrap_or_else(|| panic!("{}: still running after {CASE_LIMIT:?}", case.name));
    let stderr = String::from_utf8_lossy(&output.stderr);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(
        output.status.code(),
        Some(case.code),
        "{}: exit code\nstdout: {stdout}\nstderr: {stderr}",
        case.name
    );
    assert!(!stderr.contains("panic"), "{}: {stderr}", case.name);
    assert!(
        stderr.lines().count() <= 1,
        "{}: one line at most on stderr: {stderr}",
        case.name
    );
    for word in case.says {
        assert!(stderr.contains(word), "{}: `{word}` in {stderr}", case.name);
    }
    let after = snapshot(dir);
    for (path, bytes) in &before {
        if case.rewrites.iter().any(|r| path == Path::new(r)) {
            continue;
        }
        assert_eq!(
            after.get(path),
            Some(bytes),
            "{}: {} was lost or changed",
            case.name,
            path.display()
        );
    }
    for path in after.keys() {
        let name = path.file_name().unwrap().to_string_lossy();
        assert!(
            !name.contains(".partial"),
            "{}: half-written {} left behind",
            case.name,
            path.display()
        );
    }
    stdout.into_owned()
}

fn case(
    name: &'static str,
    args: &[&str],
    code: i32,
    says: &'static [&'static str],
    rewrites: &'static [&'static str],
) -> Case {
    Case {
        name,
        args: args.iter().map(|a| (*a).to_owned()).collect(),
        code,
        says,
        rewrites,
    }
}

/// A planned sweep of four variants on Fig. 8's ideal plant in `dir/sweep`, nothing run.
fn planned_sweep(dir: &Path) {
    ideal_fig08_sweep(dir, "small", 4, 2);
    let plan = run_bounded(
        dir,
        &["sweep", "plan", "small.toml", "--out", "sweep"].map(str::to_owned),
    )
    .unwrap();
    assert_eq!(plan.status.code(), Some(0), "{plan:?}");
}

fn run_one(dir: &Path, index: usize) {
    let output = run_bounded(
        dir,
        &["sweep", "run-one", "sweep", "--index", &index.to_string()].map(str::to_owned),
    )
    .unwrap();
    assert_eq!(output.status.code(), Some(0), "{output:?}");
}

const REPORT: &[&str] = &[
    "sweep/report.json",
    "sweep/report.md",
    "sweep/histograms.png",
    "sweep/sensitivity.png",
];

#[test]
fn a_sweep_in_every_state_ends_with_its_documented_code() {
    // Planned, nothing run.
    let dir = scratch("planned");
    planned_sweep(&dir);
    for c in [
        case(
            "status of nothing run",
            &["sweep", "status", "sweep"],
            1,
            &[],
            &[],
        ),
        case(
            "report of nothing run",
            &["sweep", "report", "sweep"],
            3,
            &[],
            REPORT,
        ),
        case(
            "run-one out of range",
            &["sweep", "run-one", "sweep", "--index", "99"],
            2,
            &["no index 99"],
            &[],
        ),
        case(
            "run-one with no index",
            &["sweep", "run-one", "sweep"],
            2,
            &["no variant index"],
            &[],
        ),
    ] {
        check(&dir, &c);
    }
    let report = std::fs::read_to_string(dir.join("sweep/report.md")).unwrap();
    assert!(
        report.lines().next().unwrap().contains("nothing to report"),
        "{report}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sweep/report.json")).unwrap())
            .unwrap();
    assert_eq!(json["empty"], true);

    // Half run: two of four.
    let dir = scratch("half");
    planned_sweep(&dir);
    run_one(&dir, 0);
    run_one(&dir, 2);
    for c in [
        case(
            "status of half run",
            &["sweep", "status", "sweep"],
            1,
            &[],
            &[],
        ),
        case(
            "report of half run",
            &["sweep", "report", "sweep"],
            0,
            &[],
            REPORT,
        ),
        case(
            "run-one of a done variant",
            &["sweep", "run-one", "sweep", "--index", "0"],
            0,
            &[],
            &[],
        ),
    ] {
        check(&dir, &c);
    }

    // Run to the end, then run again: nothing to do is no error.
    let dir = scratch("done");
    planned_sweep(&dir);
    for c in [
        case(
            "run everything",
            &["sweep", "run", "sweep", "--jobs", "2"],
            0,
            &[],
            &[],
        ),
        case(
            "run with nothing left",
            &["sweep", "run", "sweep", "--jobs", "2"],
            0,
            &[],
            &[],
        ),
        case(
            "status of all done",
            &["sweep", "status", "sweep"],
            0,
            &[],
            &[],
        ),
        case(
            "report of all done",
            &["sweep", "report", "sweep"],
            0,
            &[],
            REPORT,
        ),
    ] {
        check(&dir, &c);
    }

    // A result cut in half counts as not done, and runs again into a whole one.
    let result = dir.join("sweep/results/1.json");
    let text = std::fs::read(&result).unwrap();
    std::fs::write(&result, &text[..text.len() / 2]).unwrap();
    for c in [
        case(
            "status with a cut result",
            &["sweep", "status", "sweep"],
            1,
            &[],
            &[],
        ),
        case(
            "run-one over a cut result",
            &["sweep", "run-one", "sweep", "--index", "1"],
            0,
            &[],
            &["sweep/results/1.json"],
        ),
        case(
            "status once mended",
            &["sweep", "status", "sweep"],
            0,
            &[],
            &[],
        ),
    ] {
        check(&dir, &c);
    }
    let without_wall_time = |bytes: &[u8]| {
        let mut value: serde_json::Value = serde_json::from_slice(bytes).unwrap();
        value["metrics"]["wall_time_s"] = serde_json::Value::Null;
        value
    };
    assert_eq!(
        without_wall_time(&std::fs::read(&result).unwrap()),
        without_wall_time(&text),
        "the same result again, but for its wall-clock time"
    );

    // The results folder deleted: everything is to run again.
    std::fs::remove_dir_all(dir.join("sweep/results")).unwrap();
    for c in [
        case(
            "status with no results folder",
            &["sweep", "status", "sweep"],
            1,
            &[],
            &[],
        ),
        case(
            "report with no results folder",
            &["sweep", "report", "sweep"],
            3,
            &[],
            REPORT,
        ),
        case(
            "run-one with no results folder",
            &["sweep", "run-one", "sweep", "--index", "3"],
            0,
            &[],
            &[],
        ),
    ] {
        check(&dir, &c);
    }

    // A manifest cut short at a line, or in the middle of one.
    let dir = scratch("manifest");
    planned_sweep(&dir);
    let manifest = dir.join("sweep/manifest.jsonl");
    let whole = std::fs::read_to_string(&manifest).unwrap();
    let lines: Vec<&str> = whole.lines().collect();
    std::fs::write(&manifest, lines[..3].join("\n") + "\n").unwrap();
    for args in [
        ["sweep", "status", "sweep"].as_slice(),
        &["sweep", "report", "sweep"],
        &["sweep", "run", "sweep"],
    ] {
        check(
            &dir,
            &case(
                "a manifest cut at a line",
                args,
                2,
                &["manifest.jsonl", "line 4", "ends after 3 variants"],
                &[],
            ),
        );
    }
    std::fs::write(&manifest, &whole[..whole.len() - 20]).unwrap();
    check(
        &dir,
        &case(
            "a manifest cut in a line",
            &["sweep", "status", "sweep"],
            2,
            &["manifest.jsonl", "line 4"],
            &[],
        ),
    );

    // Not a sweep folder at all.
    let dir = scratch("not_a_sweep");
    std::fs::create_dir(dir.join("sweep")).unwrap();
    for args in [
        ["sweep", "status", "sweep"].as_slice(),
        &["sweep", "report", "sweep"],
        &["sweep", "run", "sweep"],
        &["sweep", "run-one", "sweep", "--index", "0"],
    ] {
        check(
            &dir,
            &case("not a sweep folder", args, 2, &["sweep.json"], &[]),
        );
    }
}

#[test]
fn scenario_folders_with_nothing_or_only_bad_files_are_not_success() {
    let empty = scratch("empty_folder");
    std::fs::create_dir(empty.join("scenarios")).unwrap();
    for c in [
        case(
            "suite of an empty folder",
            &["suite", "scenarios"],
            3,
            &["no scenario files", "scenarios"],
            &[],
        ),
        case(
            "check of an empty scenarios folder",
            &["check"],
            3,
            &["no scenario files"],
            &[],
        ),
        case(
            "equivalence of an empty scenarios folder",
            &["equivalence"],
            3,
            &["no scenario files"],
            &[],
        ),
        case(
            "check from a folder without baselines",
            &[
                "check",
                root().join("scenarios/fig08_path.toml").to_str().unwrap(),
            ],
            2,
            &[],
            &[],
        ),
        case(
            "suite of a missing folder",
            &["suite", "nowhere"],
            2,
            &["nowhere", "cannot list"],
            &[],
        ),
    ] {
        check(&empty, &c);
    }

    let bad = scratch("bad_folder");
    std::fs::create_dir(bad.join("scenarios")).unwrap();
    std::fs::write(bad.join("scenarios/empty.toml"), "").unwrap();
    std::fs::write(
        bad.join("scenarios/garbage.toml"),
        [0xff_u8, 0xfe, 0x00, 0x41],
    )
    .unwrap();
    std::fs::write(
        bad.join("scenarios/unclosed.toml"),
        "name = \"x\"\n[workpiece\n",
    )
    .unwrap();
    for c in [
        case(
            "suite of only bad files",
            &["suite", "scenarios"],
            2,
            &[],
            &[],
        ),
        case(
            "check of a bad file",
            &["check", "scenarios/unclosed.toml"],
            2,
            &[],
            &[],
        ),
        case(
            "run of an empty file",
            &["run", "scenarios/empty.toml"],
            2,
            &["empty.toml"],
            &[],
        ),
        case(
            "run of bytes that are no text",
            &["run", "scenarios/garbage.toml"],
            2,
            &["garbage.toml"],
            &[],
        ),
        case(
            "run of a missing file",
            &["run", "scenarios/missing.toml"],
            2,
            &["missing.toml", "cannot read"],
            &[],
        ),
        case(
            "controller-curve of a bad scenario",
            &["controller-curve", "--scenario", "scenarios/unclosed.toml"],
            2,
            &["unclosed.toml"],
            &[],
        ),
        case(
            "equivalence of a bad file",
            &["equivalence", "scenarios/empty.toml"],
            2,
            &[],
            &[],
        ),
    ] {
        check(&bad, &c);
    }
}

#[test]
fn a_trace_of_one_row_and_a_link_with_no_peer_end_in_bounded_time() {
    let dir = scratch("one_row");
    let scenario = root().join("scenarios/fig08_path.toml");
    let scenario = scenario.to_str().unwrap();
    // A trace of one period: figures over a single sample draw, the run did not finish.
    std::fs::write(
        dir.join("one.csv"),
        "time_s,phase,tool_x_m,tool_y_m,force_x_n,force_y_n\n0,approach,0.06,0.025,0,0\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("contact.csv"),
        "time_s,phase,tool_x_m,tool_y_m,force_x_n,force_y_n\n0,tracking,0.06,0.0050,0,5.39\n",
    )
    .unwrap();
    for c in [
        case(
            "score a trace of one row",
            &[
                "score",
                "one.csv",
                "--scenario",
                scenario,
                "--out",
                "one",
                "--no-rrd",
            ],
            1,
            &[],
            &[],
        ),
        case(
            "score a trace of one row in contact",
            &[
                "score",
                "contact.csv",
                "--scenario",
                scenario,
                "--out",
                "contact",
            ],
            1,
            &[],
            &[],
        ),
        case(
            "serve with no controller",
            &[
                "serve",
                scenario,
                "--listen",
                "127.0.0.1:0",
                "--hello-timeout-s",
                "1",
                "--out",
                "serve",
            ],
            1,
            &[],
            &[],
        ),
        case(
            "run --spawn with no display",
            &["run", scenario, "--out", "spawned", "--spawn"],
            0,
            &["warning", "no display", "recording.rrd instead"],
            &[],
        ),
        case(
            "control with no robot side",
            &[
                "control",
                scenario,
                "--connect",
                "127.0.0.1:9",
                "--connect-timeout-s",
                "1",
                "--out",
                "control",
            ],
            2,
            &["--connect 127.0.0.1:9"],
            &[],
        ),
    ] {
        let stdout = check_output(&dir, &c);
        if c.name.starts_with("serve") {
            assert!(stdout.contains("waiting up to 1 s"), "{}: {stdout}", c.name);
        }
        if c.name.starts_with("run --spawn") {
            assert!(
                stdout.contains("outcome"),
                "{}: the summary: {stdout}",
                c.name
            );
        }
    }
    for file in ["trace.csv", "metrics.json", "path.png", "force.png"] {
        assert!(dir.join("one").join(file).is_file(), "{file}");
        assert!(dir.join("contact").join(file).is_file(), "{file}");
    }
    assert!(dir.join("contact/recording.rrd").is_file());
    // The viewer that could not start: the recording went to the file, every output is there.
    for file in FIG08_OUTPUTS {
        assert!(dir.join("spawned").join(file).is_file(), "{file}");
    }
}
