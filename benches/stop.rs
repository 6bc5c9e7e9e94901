//! Benchmark: how soon Ctrl-C stops a long IBS (`dina itf --samples 600000`: 1.2 million
//! samples, about 11 s of Delaunay on an idle 2-core machine, then seconds of faces). Target: the
//! process gone within a second or two of wall time after the signal, on a busy machine too.
//!
//! `cargo bench --bench stop`: the signal is sent once the process has used 1.5, 6, 13 and 16
//! CPU seconds (the sample weld or the Delaunay's start, its middle, and the phases after it on
//! this machine), and the bench prints the wall and CPU time from the signal to the exit. The
//! test `hostile::ctrl_c_stops_a_long_ibs_at_once` bounds the CPU time, which load does not
//! stretch; this bench measures the wall time, which it does. With
//! `DINA_BASELINE_BIN=/path/to/older/dina`, the older binary runs each case after this one.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// CPU seconds (user + system, all threads) a running process has used.
fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    let fields: Vec<&str> = stat.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    if fields.len() < 13 {
        return 0.0;
    }
    let ticks: f64 = fields[11].parse::<f64>().unwrap_or(0.0) + fields[12].parse::<f64>().unwrap_or(0.0);
    // SAFETY: sysconf has no preconditions.
    ticks / unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64
}

fn main() {
    println!("threads: {}", std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    let mut bins = vec![("this build", env!("CARGO_BIN_EXE_dina").to_string())];
    bins.extend(std::env::var("DINA_BASELINE_BIN").ok().map(|b| ("baseline", b)));
    for at in [1.5, 6.0, 13.0, 16.0] {
        for (name, bin) in &bins {
            once(name, bin, at);
        }
    }
}

/// One run of `bin`, interrupted at `at` CPU seconds.
// The child is reaped by `wait4`, which also gives its CPU time.
#[allow(clippy::zombie_processes)]
fn once(name: &str, bin: &str, at: f64) {
    {
        let mut child = Command::new(bin)
            .args(["itf", "--samples", "600000"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let pid = child.id();
        let mut finished = None;
        while cpu_seconds(pid) < at {
            if let Some(status) = child.try_wait().unwrap() {
                finished = Some(status);
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        if let Some(status) = finished {
            println!("{name}, Ctrl-C at {at:.1} CPU s: the run ended first ({status})");
            return;
        }
        let (t, cpu) = (Instant::now(), cpu_seconds(pid));
        assert!(Command::new("kill").args(["-INT", &pid.to_string()]).status().unwrap().success());
        let (mut status, mut usage) = (0, unsafe { std::mem::zeroed::<libc::rusage>() });
        // SAFETY: `status` and `usage` are valid for wait4 to fill; `pid` is our child.
        assert_eq!(unsafe { libc::wait4(pid as i32, &mut status, 0, &mut usage) }, pid as i32);
        let wall = t.elapsed().as_secs_f64();
        let seconds = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
        let after = seconds(usage.ru_utime) + seconds(usage.ru_stime) - cpu;
        let code = if libc::WIFEXITED(status) { libc::WEXITSTATUS(status) } else { -1 };
        println!(
            "{name}, Ctrl-C at {at:.1} CPU s: exited {code} after {wall:.2} s of wall time, {after:.2} CPU s [target: 1-2 s of wall time]"
        );
        drop(child);
    }
}
