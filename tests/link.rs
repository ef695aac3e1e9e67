//! The controller across a real link (`serve` and `control` over UDP on loopback).
//!
//! | what | test |
//! |---|---|
//! | lockstep reproduces the in-process `run` of Fig. 7 and Fig. 8 bit for bit | `lockstep_over_loopback_reproduces_run_bit_for_bit` |
//! | the same through seeded loss, reordering and jitter | `lockstep_through_loss_reordering_and_jitter_still_reproduces_run` |
//! | killing the controller: the robot side holds and stops within its watchdog | `killing_the_controller_stops_the_robot_side_within_its_watchdog` |
//! | killing the robot side: the controller latches a safety stop, outputs complete | `killing_the_robot_side_stops_the_controller_within_its_watchdog` |
//! | arbitrary datagrams at a live `serve`: none applied, none panics | `bad_datagrams_at_serve_are_counted_and_never_applied` |
//! | arbitrary datagrams at `control`: only fresh, valid states answered | `bad_datagrams_at_control_are_counted_and_never_answered` |
//! | the decoder on arbitrary bytes and damaged frames: never a panic, never a message; behind a valid checksum, random bodies: never a panic, only `Malformed`; every message of every field round-trips bit for bit | `the_decoder_*` (proptest) |
//! | a hello for another scenario or other settings: refused in one line | `a_hello_for_another_scenario_or_other_settings_is_refused_in_one_line` |
//! | a version mismatch is refused at connect, both ways | `a_version_mismatch_is_refused_at_connect` |
//! | bad flags: one line naming the flag, exit 2, no panic | `bad_link_flags_name_the_flag` |
//! | the docs' worked hello is the rig's hello, byte for byte | `the_docs_worked_hello_is_the_hello_the_rig_sends` |
//! | a controller side in Python written from the docs alone: session run, every command applied bit for bit | `a_controller_side_written_from_the_docs_in_python_runs_a_session` |
//! | the Python side computes the scenario's identity from the file: another seed is refused | `the_python_side_is_refused_for_another_seed` |
//!
//! Every socket is on 127.0.0.1 with an OS-chosen port; every wait is bounded.

use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scorbot_sim::link::{
    self, Bye, Command as LinkCommand, Hello, MAX_DATAGRAM, Message, Pacing, Refuse, RobotStatus,
    SimTruth, State, Welcome,
};
use serde_json::Value;

mod common;
use common::{run_without_recording, scorbot, scratch};

const FIG07: &str = "scenarios/fig07_fuzzy_vs_constant.toml";
const FIG08: &str = "scenarios/fig08_path.toml";

fn binary() -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_scorbot-sim"));
    command.current_dir(env!("CARGO_MANIFEST_DIR"));
    command
}

/// A running `serve`, and the address it bound.
struct Served {
    child: Child,
    addr: SocketAddr,
}

/// Starts `serve SCENARIO --listen 127.0.0.1:0 --out OUT ARGS` and reads the bound address
/// from its first line.
fn serve(scenario: &str, out: &Path, args: &[&str]) -> Served {
    let mut child = binary()
        .args(["serve", scenario, "--listen", "127.0.0.1:0", "--out"])
        .arg(out)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("serve starts");
    let mut line = String::new();
    BufReader::new(child.stdout.as_mut().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .split_whitespace()
        .last()
        .and_then(|a| a.parse().ok())
        .unwrap_or_else(|| panic!("serve printed no address: {line:?}"));
    Served { child, addr }
}

fn control_command(scenario: &str, addr: SocketAddr, out: &Path, args: &[&str]) -> Command {
    let mut command = binary();
    command
        .args([
            "control",
            scenario,
            "--connect",
            &addr.to_string(),
            "--no-rrd",
            "--out",
        ])
        .arg(out)
        .args(args);
    command
}

/// Waits for `child` to exit, at most `limit`: its output, or a panic (after killing it).
fn wait_bounded(mut child: Child, limit: Duration) -> Output {
    let until = Instant::now() + limit;
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > until {
            child.kill().ok();
            panic!("process still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.wait_with_output().unwrap()
}

fn json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// metrics.json without the figures that differ between any two runs (wall-clock time) or
/// that the controller side knows only up to its last state (physics steps).
fn comparable_metrics(path: &Path) -> Value {
    fn strip(value: &mut Value) {
        if let Value::Object(map) = value {
            for key in ["wall_time_s", "real_time_factor", "physics_steps"] {
                map.remove(key);
            }
            map.values_mut().for_each(strip);
        } else if let Value::Array(items) = value {
            items.iter_mut().for_each(strip);
        }
    }
    let mut value = json(path);
    strip(&mut value);
    value
}

/// The rows of a CSV file as maps from column to text.
fn csv_rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let mut reader = csv::Reader::from_path(path).unwrap();
    let headers = reader.headers().unwrap().clone();
    reader
        .records()
        .map(|r| {
            let r = r.unwrap();
            headers
                .iter()
                .zip(r.iter())
                .map(|(h, v)| (h.to_owned(), v.to_owned()))
                .collect()
        })
        .collect()
}

fn assert_no_panic(output: &Output) {
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn lockstep_over_loopback_reproduces_run_bit_for_bit() {
    for (scenario, name) in [(FIG07, "fig07"), (FIG08, "fig08")] {
        let dir = scratch(&format!("lockstep_{name}"));
        let local = dir.join("run");
        let output = run_without_recording(scenario, &local);
        assert_eq!(output.status.code(), Some(0), "{output:?}");

        let served = serve(scenario, &dir.join("serve"), &["--lockstep"]);
        let remote = dir.join("control");
        let control = control_command(scenario, served.addr, &remote, &[])
            .output()
            .unwrap();
        assert_no_panic(&control);
        assert_eq!(control.status.code(), Some(0), "{control:?}");
        let serve_out = wait_bounded(served.child, Duration::from_secs(20));
        assert_eq!(serve_out.status.code(), Some(0), "{serve_out:?}");

        // The same trace bit for bit: every force (so within one sensor count, 0.0981 N, by
        // far), every position, every phase.
        let a = std::fs::read(local.join("trace.csv")).unwrap();
        let b = std::fs::read(remote.join("trace.csv")).unwrap();
        assert!(a == b, "{name}: the traces differ");
        // The same metrics, exactly (so within the check bands).
        assert_eq!(
            comparable_metrics(&local.join("metrics.json")),
            comparable_metrics(&remote.join("metrics.json")),
            "{name}"
        );
        // The robot side applied one command per period and never held.
        let report = json(&dir.join("serve").join("serve.json"));
        for session in report["sessions"].as_array().unwrap() {
            assert_eq!(session["held_periods"], 0, "{session}");
            assert_eq!(session["stopped"], false, "{session}");
            assert_eq!(session["link"]["dropped"]["bad_checksum"], 0, "{session}");
        }
        let link = json(&remote.join("link.json"));
        assert_eq!(
            link["runs"].as_array().unwrap().len(),
            report["sessions"].as_array().unwrap().len()
        );
        // The robot side's own trace scores to the numbers `run` printed: it measured the
        // same states, and the rig infers the law's phases from the force as the law does.
        let scored = dir.join("scored");
        let score = scorbot(&[
            "score",
            dir.join("serve").join("robot_trace.csv").to_str().unwrap(),
            "--scenario",
            scenario,
            "--out",
            scored.to_str().unwrap(),
            "--no-rrd",
        ]);
        assert_eq!(score.status.code(), Some(0), "{score:?}");
        let named_by_index = |mut metrics: Value| {
            let runs = metrics["controllers"].as_array_mut().unwrap();
            for (index, run) in runs.iter_mut().enumerate() {
                run["controller"] = Value::from(format!("run{index}"));
            }
            metrics["controller"] = Value::from("run0");
            metrics
        };
        assert_eq!(
            named_by_index(comparable_metrics(&local.join("metrics.json"))),
            comparable_metrics(&scored.join("metrics.json")),
            "{name}: the robot side's trace scores as the run"
        );
    }
}

#[test]
fn killing_the_controller_stops_the_robot_side_within_its_watchdog() {
    let dir = scratch("kill_controller");
    // Paced at twice real time: fig08 would take 19 s; the watchdog's floor of 200 ms is
    // above this shared machine's scheduling hiccups.
    let watchdog = ["--watchdog-periods", "3", "--watchdog-min-ms", "200"];
    let mut args = vec!["--pace", "2"];
    args.extend(watchdog);
    let served = serve(FIG08, &dir.join("serve"), &args);
    let mut control = control_command(FIG08, served.addr, &dir.join("control"), &watchdog)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    control.kill().unwrap();
    control.wait().unwrap();
    let killed = Instant::now();
    let out = wait_bounded(served.child, Duration::from_secs(10));
    let stopped_after = killed.elapsed();
    assert_no_panic(&out);
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    // Generous: the watchdog needs 200 ms; writing the outputs takes a few more.
    assert!(stopped_after < Duration::from_secs(5), "{stopped_after:?}");

    let report = json(&dir.join("serve").join("serve.json"));
    let session = &report["sessions"][0];
    assert_eq!(session["stopped"], true, "{session}");
    assert!(
        session["end"].as_str().unwrap().starts_with("watchdog"),
        "{session}"
    );
    // The robot trace: commands applied up to the kill, then only holds, no fewer than the
    // watchdog's periods and no more than its floor allows at this pace (200 ms x 2 = 40
    // periods of 10 ms, with a margin for a late stop). A hold brings the arm to rest: the
    // last motion once more, then half the previous each period, so the holds together
    // move it at most twice the last command's displacement.
    let rows = csv_rows(&dir.join("serve").join("robot_trace.csv"));
    let last_applied = rows.iter().rposition(|r| r["applied"] == "true").unwrap();
    assert!(
        last_applied > 50,
        "killed mid-run: {last_applied} periods applied"
    );
    let after = &rows[last_applied + 1..];
    assert!(after.len() >= 3, "{} holds", after.len());
    assert!(after.len() <= 100, "{} holds", after.len());
    assert!(
        session["end"]
            .as_str()
            .unwrap()
            .contains(&format!("{} periods", after.len())),
        "{session}"
    );
    let motion = |r: &std::collections::HashMap<String, String>| {
        f64::hypot(
            r["command_x_m"].parse().unwrap(),
            r["command_y_m"].parse().unwrap(),
        )
    };
    let mut previous = motion(&rows[last_applied]);
    let mut travel = 0.0;
    for row in after {
        assert_eq!(row["applied"], "false");
        assert!(motion(row) <= previous + 1e-12, "{row:?}");
        previous = motion(row);
        travel += previous;
    }
    assert!(
        travel <= 2.0 * motion(&rows[last_applied]) + 1e-9,
        "{travel} mm"
    );
    assert_eq!(
        session["last_applied_period"],
        rows[last_applied]["period"].parse::<u64>().unwrap()
    );
}

#[test]
fn killing_the_robot_side_stops_the_controller_within_its_watchdog() {
    let dir = scratch("kill_robot");
    let watchdog = ["--watchdog-periods", "3", "--watchdog-min-ms", "200"];
    let mut args = vec!["--pace", "2"];
    args.extend(watchdog);
    let mut served = serve(FIG08, &dir.join("serve"), &args);
    let remote = dir.join("control");
    let control = control_command(FIG08, served.addr, &remote, &watchdog)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    served.child.kill().unwrap();
    served.child.wait().unwrap();
    let killed = Instant::now();
    let out = wait_bounded(control, Duration::from_secs(10));
    assert!(
        killed.elapsed() < Duration::from_secs(5),
        "{:?}",
        killed.elapsed()
    );
    assert_no_panic(&out);
    assert_eq!(out.status.code(), Some(1), "{out:?}");

    // Complete, readable outputs up to the stop, saying why.
    let metrics = json(&remote.join("metrics.json"));
    let reason = metrics["stop_reason"].as_str().unwrap();
    assert!(reason.contains("link watchdog: no fresh state"), "{reason}");
    let rows = csv_rows(&remote.join("trace.csv"));
    assert_eq!(
        rows.len() as u64,
        metrics["control_periods"].as_u64().unwrap()
    );
    assert!(rows.len() > 50, "stopped mid-run: {} periods", rows.len());
    assert!(metrics["sim_time_s"].as_f64().unwrap() < 30.0);
    let link = json(&remote.join("link.json"));
    assert!(
        link["runs"][0]["end"]
            .as_str()
            .unwrap()
            .contains("link watchdog"),
        "{link}"
    );
    assert!(remote.join("force.png").exists());
}

/// A controller in the test: a socket on loopback speaking the protocol by hand.
struct FakeController {
    socket: UdpSocket,
    serve: SocketAddr,
}

impl FakeController {
    fn new(serve: SocketAddr) -> Self {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        socket
            .set_read_timeout(Some(Duration::from_millis(100)))
            .unwrap();
        Self { socket, serve }
    }

    fn send(&self, bytes: &[u8]) {
        self.socket.send_to(bytes, self.serve).unwrap();
    }

    /// The next decodable message, within 5 s.
    fn receive(&self) -> Message {
        let until = Instant::now() + Duration::from_secs(5);
        let mut buffer = [0u8; 2048];
        while Instant::now() < until {
            if let Ok((n, _)) = self.socket.recv_from(&mut buffer)
                && let Ok(message) = link::decode(&buffer[..n])
            {
                return message;
            }
        }
        panic!("nothing from serve within 5 s");
    }

    /// The next state with a sequence number above `after`.
    fn state_after(&self, after: Option<u64>) -> State {
        loop {
            if let Message::State(state) = self.receive()
                && after.is_none_or(|a| state.seq > a)
            {
                return *state;
            }
        }
    }
}

/// The scenario's identity on the wire (the file's bytes and its seed).
fn crc_of(scenario: &str) -> u32 {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(scenario);
    let seed = scorbot_sim::scenario::Scenario::load(&path)
        .unwrap()
        .spec
        .seed;
    link::scenario_identity(&std::fs::read(&path).unwrap(), seed)
}

fn command(session: u64, seq: u64, answers: u64, dx: f64) -> LinkCommand {
    LinkCommand {
        session,
        seq,
        answers,
        displacement_t: [dx, 0.0, 0.0],
        duration_s: 0.01,
    }
}

/// Ways to spoil a valid datagram, each of which must be dropped.
fn spoiled(valid: &[u8], i: usize) -> Vec<Vec<u8>> {
    let mut flipped = valid.to_vec();
    flipped[6 + i % (valid.len() - 10)] ^= 1 << (i % 8);
    let mut oversized = valid.to_vec();
    oversized.resize(MAX_DATAGRAM + 1 + i, 0xAB);
    vec![
        valid[..valid.len() - 1 - i % 5].to_vec(),
        valid[..3].to_vec(),
        flipped,
        oversized,
        Vec::new(),
        (0..(i * 37 % 300)).map(|b| (b * 131 + i) as u8).collect(),
    ]
}

#[test]
fn bad_datagrams_at_serve_are_counted_and_never_applied() {
    let dir = scratch("fuzz_serve");
    let served = serve(
        FIG08,
        &dir.join("serve"),
        &[
            "--lockstep",
            "--resend-ms",
            "500",
            "--hello-timeout-s",
            "10",
        ],
    );
    let fake = FakeController::new(served.addr);
    let session = 0x5eed;
    let hello = Message::Hello(Hello {
        session,
        scenario: "fig08_path".into(),
        scenario_crc: crc_of(FIG08),
        run_index: 0,
        period_s: 0.01,
    });
    fake.send(&link::encode(&hello));
    assert!(matches!(fake.receive(), Message::Welcome(w) if w.session == session));

    // Valid commands move by 1–20 µm along x; every bad one by 0.7 mm, so any applied bad
    // command would show in the robot trace.
    const BAD_DX: f64 = 7e-4;
    let mut last: Option<u64> = None;
    let mut sent_valid = Vec::new();
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    for period in 0..20u64 {
        let state = fake.state_after(last);
        last = Some(state.seq);
        let k = state.seq;
        // Sequence numbers: the bad commands of period k take 10k + 1 … 10k + 4, the valid
        // one 10k + 9, so each bad one is new when it arrives and judged on its merits.
        let mut bad_commands = vec![
            command(session + 1, 10 * k + 1, k, BAD_DX), // another session
            command(session, 10 * k + 2, k + 5, BAD_DX), // answers a state not yet sent
            LinkCommand {
                duration_s: 0.02, // not the control period
                ..command(session, 10 * k + 3, k, BAD_DX)
            },
            command(session, 10 * k + 4, k, 0.05), // 5 m/s: too fast
        ];
        if k > 0 {
            // New, but answers the state the last applied command answered: stale.
            bad_commands.push(command(session, 10 * k + 7, k - 1, BAD_DX));
        }
        for bad in bad_commands {
            fake.send(&link::encode(&Message::Command(bad)));
        }
        // Valid ones, spoiled on the wire.
        let good = command(session, 10 * k + 9, k, 1e-6 * (period + 1) as f64);
        let bytes = link::encode(&Message::Command(good));
        for bytes in spoiled(&bytes, period as usize) {
            fake.send(&bytes);
        }
        // Another version, a NaN: well framed, still dropped.
        fake.send(&link::encode_as(
            &Message::Command(command(session, 10 * k + 5, k, BAD_DX)),
            2,
        ));
        let nan = command(session, 10 * k + 6, k, f64::NAN);
        fake.send(&link::encode(&Message::Command(nan)));
        // Random bytes, and the valid command with random bytes overwritten.
        for _ in 0..10 {
            let length = rng.random_range(0..700);
            fake.send(&(0..length).map(|_| rng.random::<u8>()).collect::<Vec<_>>());
            let mut mutated = bytes.clone();
            for _ in 0..rng.random_range(1..4) {
                let at = rng.random_range(0..mutated.len());
                mutated[at] ^= rng.random_range(1..=255u8);
            }
            fake.send(&mutated);
        }
        // The real one, then a replay of it and of the one before (duplicate, out of order).
        fake.send(&bytes);
        sent_valid.push(good.displacement_t[0]);
        fake.send(&bytes);
        if k > 0 {
            let old = command(session, 10 * (k - 1) + 9, k - 1, BAD_DX);
            fake.send(&link::encode(&Message::Command(old)));
        }
    }
    let bye = Message::Bye(Bye {
        session,
        completed: true,
        reason: "test over".into(),
    });
    for _ in 0..3 {
        fake.send(&link::encode(&bye));
    }
    let out = wait_bounded(served.child, Duration::from_secs(20));
    assert_no_panic(&out);
    assert_eq!(out.status.code(), Some(0), "{out:?}");

    let rows = csv_rows(&dir.join("serve").join("robot_trace.csv"));
    let applied: Vec<f64> = rows
        .iter()
        .filter(|r| r["applied"] == "true")
        .map(|r| r["command_x_m"].parse::<f64>().unwrap())
        .collect();
    assert_eq!(applied.len(), sent_valid.len(), "{rows:?}");
    for (a, v) in applied.iter().zip(&sent_valid) {
        assert!((a - v).abs() < 1e-12, "applied {a}, sent {v}");
        assert!((a - BAD_DX).abs() > 1e-4);
    }
    let report = json(&dir.join("serve").join("serve.json"));
    let dropped = &report["sessions"][0]["link"]["dropped"];
    for reason in [
        "truncated",
        "oversized",
        "bad_checksum",
        "bad_magic",
        "wrong_version",
        "malformed",
        "wrong_session",
        "duplicate",
        "out_of_order",
        "invalid",
        "stale",
    ] {
        assert!(dropped[reason].as_u64().unwrap() > 0, "{reason}: {dropped}");
    }
}

/// A robot side in the test: answers control's hello, then sends states of its own making.
#[test]
fn bad_datagrams_at_control_are_counted_and_never_answered() {
    let dir = scratch("fuzz_control");
    let robot = UdpSocket::bind("127.0.0.1:0").unwrap();
    robot
        .set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let addr = robot.local_addr().unwrap();
    let remote = dir.join("control");
    let control = control_command(FIG08, addr, &remote, &["--watchdog-min-ms", "0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut buffer = [0u8; 2048];
    let until = Instant::now() + Duration::from_secs(10);
    let (session, peer) = loop {
        assert!(Instant::now() < until, "no hello within 10 s");
        if let Ok((n, from)) = robot.recv_from(&mut buffer)
            && let Ok(Message::Hello(hello)) = link::decode(&buffer[..n])
        {
            break (hello.session, from);
        }
    };
    let welcome = Message::Welcome(Welcome {
        session,
        run_index: 0,
        period_s: 0.01,
        pacing: Pacing::Lockstep,
        // The controller's watchdog: three of these (1.5 s), ample for this test's thread.
        resend_s: 0.5,
        watchdog_periods: 3,
    });
    robot.send_to(&link::encode(&welcome), peer).unwrap();
    let state = |seq: u64, session: u64| State {
        session,
        seq,
        time_s: seq as f64 * 0.01,
        joint_angles_rad: Some([0.0; 5]),
        tool_centre_t: [0.06, 0.025, 0.01],
        sensor_origin_t: [0.06, 0.025, 0.26],
        sensor_rotation_t: [1.0, 0.0, 0.0, 0.0],
        force_s: [0.0; 3],
        torque_s: [0.0; 3],
        status: RobotStatus::Running,
        sim_truth: Some(SimTruth {
            contact_force_t: [0.0; 3],
            probe_centre_t: [0.06, 0.025, 0.01],
            physics_steps: seq * 10,
        }),
    };
    let mut answered = Vec::new();
    let receive_command = |answered: &mut Vec<u64>| {
        let until = Instant::now() + Duration::from_secs(5);
        let mut buffer = [0u8; 2048];
        while Instant::now() < until {
            if let Ok((n, _)) = robot.recv_from(&mut buffer)
                && let Ok(Message::Command(c)) = link::decode(&buffer[..n])
            {
                answered.push(c.answers);
                return;
            }
        }
        panic!("no command within 5 s");
    };
    for seq in 0..10u64 {
        let valid = link::encode(&Message::State(Box::new(state(seq, session))));
        for bytes in spoiled(&valid, seq as usize) {
            robot.send_to(&bytes, peer).unwrap();
        }
        for bad in [
            link::encode(&Message::State(Box::new(state(seq + 100, session + 1)))),
            link::encode_as(&Message::State(Box::new(state(seq + 100, session))), 9),
        ] {
            robot.send_to(&bad, peer).unwrap();
        }
        if seq > 1 {
            // An old state, out of order.
            let old = link::encode(&Message::State(Box::new(state(seq - 2, session))));
            robot.send_to(&old, peer).unwrap();
        }
        robot.send_to(&valid, peer).unwrap();
        receive_command(&mut answered);
    }
    // Silence: the controller's watchdog stops it.
    let out = wait_bounded(control, Duration::from_secs(10));
    assert_no_panic(&out);
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    // Every command answered a valid state, in order, and nothing else.
    assert_eq!(answered, (0..10).collect::<Vec<_>>());
    let link_report = json(&remote.join("link.json"));
    let dropped = &link_report["runs"][0]["link"]["dropped"];
    for reason in [
        "truncated",
        "oversized",
        "bad_checksum",
        "wrong_version",
        "wrong_session",
        "out_of_order",
    ] {
        assert!(dropped[reason].as_u64().unwrap() > 0, "{reason}: {dropped}");
    }
    let metrics = json(&remote.join("metrics.json"));
    assert_eq!(metrics["control_periods"], 10);
    assert!(
        metrics["stop_reason"]
            .as_str()
            .unwrap()
            .contains("link watchdog"),
        "{metrics}"
    );
}

#[test]
fn a_version_mismatch_is_refused_at_connect() {
    // A robot side of version 2: control refuses it in one line.
    let dir = scratch("version");
    let robot = UdpSocket::bind("127.0.0.1:0").unwrap();
    robot
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    let control = control_command(
        FIG08,
        robot.local_addr().unwrap(),
        &dir.join("control"),
        &[],
    )
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let mut buffer = [0u8; 2048];
    let (n, peer) = robot.recv_from(&mut buffer).unwrap();
    let Ok(Message::Hello(hello)) = link::decode(&buffer[..n]) else {
        panic!("not a hello");
    };
    let refuse = link::refusal(hello.session, "version 2 says no");
    robot.send_to(&link::encode_as(&refuse, 2), peer).unwrap();
    let out = wait_bounded(control, Duration::from_secs(10));
    assert_one_line(&out, "--connect", "protocol version 2");
    assert!(!dir.join("control").join("trace.csv").exists());

    // A controller of version 2: serve refuses it, in its own version, and keeps serving.
    let served = serve(
        FIG08,
        &dir.join("serve"),
        &["--lockstep", "--hello-timeout-s", "2"],
    );
    let fake = FakeController::new(served.addr);
    let hello = Message::Hello(Hello {
        session: 9,
        scenario: "fig08_path".into(),
        scenario_crc: crc_of(FIG08),
        run_index: 0,
        period_s: 0.01,
    });
    fake.send(&link::encode_as(&hello, 2));
    let mut buffer = [0u8; 2048];
    let (n, _) = fake.socket.recv_from(&mut buffer).unwrap();
    assert_eq!(
        link::frame_version(&buffer[..n]),
        Some(link::PROTOCOL_VERSION)
    );
    let Ok(Message::Refuse(refuse)) = link::decode(&buffer[..n]) else {
        panic!("not a refusal");
    };
    assert!(refuse.reason.contains("protocol version 2"), "{refuse:?}");
    // No controller of this version comes: serve gives up after its hello timeout.
    let out = wait_bounded(served.child, Duration::from_secs(20));
    assert_no_panic(&out);
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let report = json(&dir.join("serve").join("serve.json"));
    assert!(
        report["refused"][0]
            .as_str()
            .unwrap()
            .contains("protocol version 2")
    );
}

fn assert_one_line(output: &Output, flag: &str, needle: &str) {
    let err = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "stderr: {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "one line expected: {err}"
    );
    assert!(err.contains(flag), "names {flag}: {err}");
    assert!(err.contains(needle), "says {needle:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bad_link_flags_name_the_flag() {
    let dir = scratch("bad_flags");
    let out: PathBuf = dir.join("out");
    let out = out.to_str().unwrap();
    let serve_with = |args: &[&str]| {
        let mut all = vec!["serve", FIG08, "--out", out];
        all.extend(args);
        scorbot(&all)
    };
    let control_with = |args: &[&str]| {
        let mut all = vec!["control", FIG08, "--out", out, "--no-rrd"];
        all.extend(args);
        scorbot(&all)
    };
    let listen = ["--listen", "127.0.0.1:0"];
    let cases: Vec<(Output, &str, &str)> = vec![
        (
            serve_with(&["--listen", "nowhere"]),
            "--listen",
            "not an address",
        ),
        (
            serve_with(&["--listen", "127.0.0.1:99999"]),
            "--listen",
            "not an address",
        ),
        (
            serve_with(&[&listen[..], &["--link-loss", "1.5"]].concat()),
            "--link-loss",
            "fraction",
        ),
        (
            serve_with(&[&listen[..], &["--link-reorder", "NaN"]].concat()),
            "--link-reorder",
            "fraction",
        ),
        (
            serve_with(&[&listen[..], &["--link-latency-ms=-5"]].concat()),
            "--link-latency-ms",
            "delay",
        ),
        (
            serve_with(&[&listen[..], &["--pace", "0"]].concat()),
            "--pace",
            "positive",
        ),
        (
            serve_with(&[&listen[..], &["--watchdog-periods", "0"]].concat()),
            "--watchdog-periods",
            "from 1",
        ),
        (
            control_with(&["--connect", "robot"]),
            "--connect",
            "not an address",
        ),
        (
            control_with(&["--connect", "127.0.0.1:9", "--link-loss", "NaN"]),
            "--link-loss",
            "fraction",
        ),
        (
            control_with(&["--connect", "127.0.0.1:9", "--link-jitter-ms", "inf"]),
            "--link-jitter-ms",
            "delay",
        ),
        // Nobody listens on port 9 of loopback: refused at once, or no answer in time.
        (
            control_with(&["--connect", "127.0.0.1:9", "--connect-timeout-s", "1"]),
            "--connect 127.0.0.1:9",
            "",
        ),
    ];
    for (output, flag, needle) in &cases {
        assert_one_line(output, flag, needle);
    }
    assert!(!dir.join("out").join("trace.csv").exists());
}

/// A unit quaternion (i, j, k, w), uniform over the rotations and both signs: a point drawn
/// uniformly in the unit 4-ball (away from its centre) pushed out onto the sphere.
fn any_rotation() -> impl Strategy<Value = [f64; 4]> {
    prop::array::uniform4(-1.0..1.0f64)
        .prop_filter("in the unit ball, away from its centre", |q| {
            (0.1..=1.0).contains(&q.iter().map(|c| c * c).sum::<f64>().sqrt())
        })
        .prop_map(|q| {
            let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
            q.map(|c| c / norm)
        })
}

/// Any text a message may carry: up to 50 characters of any kind (at most 4 bytes each, so
/// within [`link::MAX_TEXT`]).
fn any_text() -> impl Strategy<Value = String> {
    prop::collection::vec(any::<char>(), 0..=50).prop_map(String::from_iter)
}

/// Every status, with its count or reason drawn.
fn any_status() -> impl Strategy<Value = RobotStatus> {
    prop_oneof![
        Just(RobotStatus::Running),
        any::<u32>().prop_map(|missed_periods| RobotStatus::Holding { missed_periods }),
        any_text().prop_map(|reason| RobotStatus::Stopped { reason }),
    ]
}

/// A state with every field drawn: any rotation, torque apart from the force, any status,
/// with or without joints and ground truth.
fn any_state() -> impl Strategy<Value = Message> {
    let point = || prop::array::uniform3(-1.0..1.0f64);
    (
        (any::<u64>(), any::<u64>(), -1e3..1e3f64),
        prop::option::of(prop::array::uniform5(-4.0..4.0f64)),
        (point(), point(), any_rotation()),
        (
            prop::array::uniform3(-50.0..50.0f64),
            prop::array::uniform3(-5.0..5.0f64),
        ),
        any_status(),
        prop::option::of((prop::array::uniform3(-50.0..50.0f64), point(), any::<u64>())),
    )
        .prop_map(
            |(
                (session, seq, time_s),
                joints,
                (centre, origin, rotation),
                (force, torque),
                status,
                truth,
            )| {
                Message::State(Box::new(State {
                    session,
                    seq,
                    time_s,
                    joint_angles_rad: joints,
                    tool_centre_t: centre,
                    sensor_origin_t: origin,
                    sensor_rotation_t: rotation,
                    force_s: force,
                    torque_s: torque,
                    status,
                    sim_truth: truth.map(|(contact_force_t, probe_centre_t, physics_steps)| {
                        SimTruth {
                            contact_force_t,
                            probe_centre_t,
                            physics_steps,
                        }
                    }),
                }))
            },
        )
}

fn any_command() -> impl Strategy<Value = Message> {
    (
        any::<u64>(),
        any::<u64>(),
        any::<u64>(),
        prop::array::uniform3(-1e-3..1e-3f64),
        1e-4..1.0f64,
    )
        .prop_map(|(session, seq, answers, displacement_t, duration_s)| {
            Message::Command(LinkCommand {
                session,
                seq,
                answers,
                displacement_t,
                duration_s,
            })
        })
}

/// Any message of the protocol, each variant with every field drawn.
fn any_message() -> impl Strategy<Value = Message> {
    let hello = (
        any::<u64>(),
        any_text(),
        any::<u32>(),
        any::<u32>(),
        1e-4..1.0f64,
    )
        .prop_map(|(session, scenario, scenario_crc, run_index, period_s)| {
            Message::Hello(Hello {
                session,
                scenario,
                scenario_crc,
                run_index,
                period_s,
            })
        });
    let pacing = prop_oneof![
        Just(Pacing::Lockstep),
        (1e-3..1e3f64).prop_map(|pace| Pacing::RealTime { pace }),
    ];
    let welcome = (
        any::<u64>(),
        any::<u32>(),
        1e-4..1.0f64,
        pacing,
        0.0..10.0f64,
        any::<u32>(),
    )
        .prop_map(
            |(session, run_index, period_s, pacing, resend_s, watchdog_periods)| {
                Message::Welcome(Welcome {
                    session,
                    run_index,
                    period_s,
                    pacing,
                    resend_s,
                    watchdog_periods,
                })
            },
        );
    let refuse = (any::<u64>(), any_text())
        .prop_map(|(session, reason)| Message::Refuse(Refuse { session, reason }));
    let bye = (any::<u64>(), any::<bool>(), any_text()).prop_map(|(session, completed, reason)| {
        Message::Bye(Bye {
            session,
            completed,
            reason,
        })
    });
    prop_oneof![hello, welcome, refuse, any_state(), any_command(), bye]
}

/// `body` framed as this protocol's version with a valid checksum, built from the layout
/// docs/link.md gives rather than by the encoder: magic, version (u16 little-endian), body,
/// CRC-32 (IEEE) of all before it (u32 little-endian).
fn framed(body: &[u8]) -> Vec<u8> {
    let mut bytes = b"SCBL".to_vec();
    bytes.extend(link::PROTOCOL_VERSION.to_le_bytes());
    bytes.extend(body);
    let crc = crc32fast::hash(&bytes);
    bytes.extend(crc.to_le_bytes());
    bytes
}

/// A message body behind a valid checksum, for the parsing behind it: random bytes after
/// a variant index in range (so each message's fields are read), or a valid message's body
/// with a byte changed, cut short or with bytes inserted.
fn any_checksummed_body() -> impl Strategy<Value = Vec<u8>> {
    let random =
        (0..6u8, prop::collection::vec(any::<u8>(), 0..480)).prop_map(|(variant, rest)| {
            let mut body = vec![variant];
            body.extend(rest);
            body
        });
    let damaged = (
        any_message(),
        any::<prop::sample::Index>(),
        any::<u8>(),
        0..3u8,
        prop::collection::vec(any::<u8>(), 1..16),
    )
        .prop_map(|(message, at, byte, how, inserted)| {
            let bytes = link::encode(&message);
            let mut body = bytes[6..bytes.len() - 4].to_vec();
            let at = at.index(body.len());
            match how {
                0 => body[at] = byte,
                1 => body.truncate(at),
                _ => {
                    body.splice(at..at, inserted);
                }
            }
            body
        });
    prop_oneof![random, damaged]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn the_decoder_never_panics_on_arbitrary_bytes(
        bytes in prop::collection::vec(any::<u8>(), 0..700),
    ) {
        // Arbitrary bytes are refused (a 32-bit checksum over random bytes matches once in
        // four billion, and then the message must decode too).
        prop_assert!(link::decode(&bytes).is_err());
    }

    #[test]
    fn the_decoder_never_panics_behind_a_valid_checksum(body in any_checksummed_body()) {
        // A whole frame of this version: the message decodes, or is malformed (a frame
        // with no message at all is short of the shortest); what decodes is a message the
        // encoder sends and the decoder takes back as it is.
        match link::decode(&framed(&body)) {
            Ok(message) => {
                prop_assert_eq!(link::decode(&link::encode(&message)), Ok(message));
            }
            Err(error) if body.is_empty() => {
                prop_assert_eq!(error, link::DecodeError::Truncated);
            }
            Err(error) => prop_assert_eq!(error, link::DecodeError::Malformed),
        }
    }

    #[test]
    fn the_decoder_refuses_every_damaged_frame(
        message in any_message(),
        at in any::<prop::sample::Index>(),
        flip in 1..=255u8,
        cut in any::<prop::sample::Index>(),
        tail in prop::collection::vec(any::<u8>(), 1..64),
    ) {
        let bytes = link::encode(&message);
        prop_assert!(bytes.len() <= MAX_DATAGRAM);
        // The frame is the documented one, and the message comes back exactly: equal, and
        // sent again as the same bytes (every f64 bit for bit, the sign of a zero too).
        let body = &bytes[6..bytes.len() - 4];
        prop_assert_eq!(&framed(body), &bytes);
        let decoded = link::decode(&bytes);
        prop_assert_eq!(&decoded, &Ok(message));
        prop_assert_eq!(link::encode(&decoded.unwrap()), bytes.clone());
        // One byte changed: CRC-32 catches every error confined to 32 bits.
        let mut flipped = bytes.clone();
        flipped[at.index(bytes.len())] ^= flip;
        prop_assert!(link::decode(&flipped).is_err());
        // Cut short, or with bytes after it.
        prop_assert!(link::decode(&bytes[..cut.index(bytes.len())]).is_err());
        let mut longer = bytes.clone();
        longer.extend(&tail);
        prop_assert!(link::decode(&longer).is_err());
        // Another version: refused as such, whatever the message.
        let other = link::encode_as(&link::decode(&bytes).unwrap(), link::PROTOCOL_VERSION + 1);
        prop_assert_eq!(
            link::decode(&other),
            Err(link::DecodeError::WrongVersion(link::PROTOCOL_VERSION + 1))
        );
    }
}

#[test]
fn lockstep_through_loss_reordering_and_jitter_still_reproduces_run() {
    // Faults on both sides, seeded: every lost state or command is recovered by the robot
    // side's resend and the controller's answer to it, a reordered or late datagram is
    // dropped as a duplicate or out of order, and the world sees the same commands in the
    // same order, so the trace is the in-process one bit for bit.
    let dir = scratch("lockstep_faults");
    let local = dir.join("run");
    let output = run_without_recording(FIG07, &local);
    assert_eq!(output.status.code(), Some(0), "{output:?}");
    // A watchdog of thirty silences (600 ms): three in a row (a lost command, then its
    // resends lost or held) come often enough at these rates to stop a run of 3000 periods,
    // and the tests run side by side on two cores.
    let faults = [
        "--watchdog-periods",
        "30",
        "--link-loss",
        "0.02",
        "--link-reorder",
        "0.05",
        "--link-jitter-ms",
        "0.5",
    ];
    let mut serve_args = vec!["--lockstep", "--resend-ms", "20"];
    serve_args.extend(faults);
    let served = serve(FIG07, &dir.join("serve"), &serve_args);
    let remote = dir.join("control");
    let control = control_command(FIG07, served.addr, &remote, &faults)
        .output()
        .unwrap();
    assert_no_panic(&control);
    assert_eq!(control.status.code(), Some(0), "{control:?}");
    let serve_out = wait_bounded(served.child, Duration::from_secs(60));
    assert_eq!(serve_out.status.code(), Some(0), "{serve_out:?}");
    let a = std::fs::read(local.join("trace.csv")).unwrap();
    let b = std::fs::read(remote.join("trace.csv")).unwrap();
    assert!(a == b, "the traces differ");
    // The faults did happen, and were recovered from.
    let link = json(&remote.join("link.json"));
    let report = json(&dir.join("serve").join("serve.json"));
    for (side, stats) in [
        ("controller", &link["runs"][0]["link"]),
        ("robot", &report["sessions"][0]["link"]),
    ] {
        assert!(
            stats["injected_losses"].as_u64().unwrap() > 0,
            "{side}: {stats}"
        );
        assert!(
            stats["injected_reorders"].as_u64().unwrap() > 0,
            "{side}: {stats}"
        );
        assert!(stats["resent"].as_u64().unwrap() > 0, "{side}: {stats}");
    }
}

#[test]
fn a_hello_for_another_scenario_or_other_settings_is_refused_in_one_line() {
    let dir = scratch("refused");
    let served = serve(
        FIG08,
        &dir.join("serve"),
        &["--lockstep", "--hello-timeout-s", "3"],
    );
    let other = control_command(FIG07, served.addr, &dir.join("fig07"), &[])
        .output()
        .unwrap();
    assert_one_line(
        &other,
        "--connect",
        "refused by the robot side: this robot side serves scenario fig08_path, not fig07",
    );
    let reseeded = control_command(FIG08, served.addr, &dir.join("fig08"), &["--seed", "3"])
        .output()
        .unwrap();
    assert_one_line(&reseeded, "--connect", "differs between the two sides");
    let out = wait_bounded(served.child, Duration::from_secs(20));
    assert_no_panic(&out);
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let report = json(&dir.join("serve").join("serve.json"));
    // At least one refusal each (a hello resent while the world was being built is refused
    // again).
    let refused = report["refused"].as_array().unwrap();
    assert!(
        refused
            .iter()
            .any(|r| r.as_str().unwrap().contains("not fig07")),
        "{report}"
    );
    assert!(
        refused
            .iter()
            .any(|r| r.as_str().unwrap().contains("differs")),
        "{report}"
    );
    assert_eq!(report["sessions"].as_array().unwrap().len(), 0, "{report}");
}

/// The controller side written in Python from docs/link.md alone (standard library only).
const PYTHON_SIDE: &str = "tests/link_python/controller_side.py";

fn python_side(addr: SocketAddr, args: &[&str]) -> Output {
    let child = Command::new("python3")
        .arg(PYTHON_SIDE)
        .args(["--connect", &addr.to_string(), "--scenario", FIG08])
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python3 runs");
    wait_bounded(child, Duration::from_secs(60))
}

#[test]
fn the_docs_worked_hello_is_the_hello_the_rig_sends() {
    let page = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/link.md"))
        .unwrap();
    let block = page
        .split_once("<!-- hello-example -->")
        .and_then(|(_, after)| after.split("```").nth(1))
        .expect("docs/link.md has the worked hello example");
    let documented: Vec<u8> = block
        .trim_start_matches("text")
        .split_whitespace()
        .map(|byte| u8::from_str_radix(byte, 16).unwrap())
        .collect();
    let hello = Message::Hello(Hello {
        session: 0x5eed,
        scenario: "fig08_path".into(),
        scenario_crc: 0x1234_5678,
        run_index: 0,
        period_s: 0.01,
    });
    assert_eq!(link::encode(&hello), documented);
    let python = Command::new("python3")
        .args([PYTHON_SIDE, "--self-test"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("python3 runs");
    assert!(python.status.success(), "{python:?}");
}

#[test]
fn a_controller_side_written_from_the_docs_in_python_runs_a_session() {
    let dir = scratch("python_side");
    let served = serve(
        FIG08,
        &dir.join("serve"),
        &["--lockstep", "--hello-timeout-s", "30"],
    );
    let log = dir.join("python.json");
    let python = python_side(
        served.addr,
        &["--periods", "50", "--log", log.to_str().unwrap()],
    );
    assert!(python.status.success(), "{python:?}");
    let out = wait_bounded(served.child, Duration::from_secs(30));
    assert_no_panic(&out);
    // The Python side's bye says it did not close the loop: the robot side ends with it.
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let report = json(&dir.join("serve").join("serve.json"));
    let session = &report["sessions"][0];
    assert_eq!(session["commands_applied"], 50, "{report}");
    assert_eq!(session["held_periods"], 0, "{report}");
    let dropped = session["link"]["dropped"].as_object().unwrap();
    assert!(dropped.values().all(|count| count == 0), "{report}");
    assert!(
        report["end"]
            .as_str()
            .unwrap()
            .contains("python controller side: done after 50 periods"),
        "{report}"
    );
    // What the robot side applied is what Python sent, bit for bit, state by state.
    let sent = json(&log);
    let commands = sent["commands"].as_array().unwrap();
    assert_eq!(commands.len(), 50);
    let rows = csv_rows(&dir.join("serve").join("robot_trace.csv"));
    let applied: Vec<_> = rows.iter().filter(|row| row["applied"] == "true").collect();
    assert_eq!(applied.len(), 50);
    for command in commands {
        let answers = command["answers"].as_u64().unwrap().to_string();
        let row = applied
            .iter()
            .find(|row| row["answered"] == answers)
            .unwrap_or_else(|| panic!("no applied row answers state {answers}"));
        for (column, key) in [
            ("command_x_m", "dx_m"),
            ("command_y_m", "dy_m"),
            ("command_z_m", "dz_m"),
        ] {
            let robot: f64 = row[column].parse().unwrap();
            assert_eq!(
                robot.to_bits(),
                command[key].as_f64().unwrap().to_bits(),
                "state {answers}, {column}"
            );
        }
    }
    // And every state Python decoded is the one the robot side recorded (the state after the
    // last command is sent but not served).
    let mut matched = 0;
    for state in sent["states"].as_array().unwrap() {
        let seq = state["seq"].as_u64().unwrap().to_string();
        if let Some(row) = rows.iter().find(|row| row["period"] == seq) {
            matched += 1;
            let time: f64 = row["time_s"].parse().unwrap();
            assert_eq!(time.to_bits(), state["time_s"].as_f64().unwrap().to_bits());
            let tool_x: f64 = row["tool_x_m"].parse().unwrap();
            assert_eq!(
                tool_x.to_bits(),
                state["tool_centre_t"][0].as_f64().unwrap().to_bits()
            );
        }
    }
    assert_eq!(matched, rows.len());
}

#[test]
fn the_python_side_is_refused_for_another_seed() {
    let dir = scratch("python_refused");
    let served = serve(
        FIG08,
        &dir.join("serve"),
        &["--lockstep", "--hello-timeout-s", "5"],
    );
    let python = python_side(served.addr, &["--seed", "999", "--periods", "5"]);
    assert_eq!(python.status.code(), Some(2), "{python:?}");
    let stderr = String::from_utf8_lossy(&python.stderr);
    assert!(stderr.contains("differs between the two sides"), "{stderr}");
    let out = wait_bounded(served.child, Duration::from_secs(30));
    assert_no_panic(&out);
}
