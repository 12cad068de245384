//! `pitwall bench --soak SECONDS`: the drive screen's real loop for a long while, as a user
//! leaves it running: the built-in simulator, three cameras recorded, a model driving, the
//! expert taking over every few seconds and handing back, the screen redrawn onto a test
//! terminal. It reports resident memory each minute, frames dropped anywhere on the way, and
//! the key-to-simulator, hand-over and redraw 99th percentiles per minute, beside the first minute's, with
//! controls that show what the machine alone did in the same minutes ([`super::soak_control`]).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

use super::soak_control::{CpuTicks, MachineShares, RedrawControl};
use crate::model::{Model, ModelMeta, PilotNet};
use crate::tui::event::{Event, EventSender, Input};
use crate::tui::session::resident_vec;
use crate::tui::{DriveOptions, KeyWait, Trace};

/// One minute of the run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SoakMinute {
    /// Minutes from the start, 1-based.
    pub minute: u32,
    /// Resident memory at its end, MiB.
    pub rss_mib: f64,
    /// Key-to-simulator latency, 99th percentile, ms (`None`: no key reached the sim): from
    /// each driving key's stamp to its command entering the simulator thread's channel, as
    /// the loop saw it (every key counts, not only the last before each frame).
    pub key_to_sim_ms_p99: Option<f64>,
    /// The loop's hand-over of each screen (the state's snapshot given to the painter), 99th
    /// percentile, ms: the loop's whole share of a screen, the longest a key waits behind one.
    pub handover_ms_p99: Option<f64>,
    /// Redraw time, 99th percentile, ms: the painter drawing a screen from its snapshot.
    pub redraw_ms_p99: Option<f64>,
    /// The painter's writes of those screens to the (test) terminal, 99th percentile, ms.
    pub paint_ms_p99: Option<f64>,
    /// The CPU time of those redraws on the painter's thread, 99th percentile, ms (`None` where
    /// the OS keeps no per-thread count): what the redraw worked, without the time it waited.
    pub redraw_cpu_ms_p99: Option<f64>,
    /// The control: a fixed redraw (a frozen app's screen, the camera encoded afresh each
    /// time) drawn four times a second beside the loop, wall time, 99th percentile, ms.
    pub fixed_redraw_ms_p99: Option<f64>,
    /// The fixed redraw's CPU time, 99th percentile, ms.
    pub fixed_redraw_cpu_ms_p99: Option<f64>,
    /// How the machine's CPU time went in the minute (`None` where `/proc` does not say).
    pub machine: Option<MachineShares>,
    /// Driving keys in the minute.
    pub key_samples: usize,
    /// Of those, the keys that took over a millisecond.
    pub keys_over_1ms: usize,
    /// The control: a bare thread-to-thread channel hop sent with each driving key, 99th
    /// percentile, ms. What the machine's scheduling alone costs a wake-up at those moments.
    pub channel_hop_ms_p99: Option<f64>,
    /// Of the control's hops, those that took over a millisecond.
    pub hops_over_1ms: usize,
    /// Redraws in the minute.
    pub redraws: usize,
    /// The key that took longest from its stamp to its command's leaving the loop, and where
    /// that time went.
    pub slowest_key: Option<KeyBreakdown>,
}

/// Where one key's time went in the loop, ms.
#[derive(Debug, Clone, serde::Serialize)]
pub struct KeyBreakdown {
    /// From its stamp to the loop's waking for it (a hand-over or other work in progress, or
    /// the thread waiting to be scheduled).
    pub to_wake_ms: f64,
    /// From the wake to its turn (events ahead of it in the channel).
    pub queued_ms: f64,
    /// The app's update on it.
    pub update_ms: f64,
    /// From the update to the send of the command carrying its input time (the commands
    /// executed before it).
    pub send_ms: f64,
    /// The hand-over in progress at its stamp, if one was: its length.
    pub behind_handover_ms: Option<f64>,
    /// Events handled before it after the wake.
    pub queued_before: u32,
}

/// What the soak found.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SoakReport {
    /// Wall seconds driven.
    pub seconds: f64,
    /// Resident memory at the end of the first minute, MiB (the baseline: caches are warm).
    pub rss_after_first_minute_mib: f64,
    /// Resident memory at the end, MiB.
    pub rss_end_mib: f64,
    /// Growth from the first minute's end to the end, percent.
    pub rss_growth_pct: f64,
    /// Frames the simulator numbered.
    pub frames_simulated: u64,
    /// Frames the drive screen received.
    pub frames_received: u64,
    /// Frames in the recorded session.
    pub frames_recorded: usize,
    /// Frames the recorder was too far behind to take.
    pub frames_not_recorded: u64,
    /// Frames missing between the session's first and last recorded frame, counted from the
    /// steps in their frame times longer than one frame period (the frames before the
    /// recording started, and after it stopped, are not in it).
    pub frames_missing_in_recording: u64,
    /// Takeovers by the scripted expert.
    pub interventions: u32,
    /// Per minute.
    pub minutes: Vec<SoakMinute>,
}

impl SoakReport {
    /// A readable summary.
    pub fn table(&self) -> String {
        let fmt = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |v| format!("{v:.3}"));
        let mut out = format!(
            "soak: {:.0} s, rss {:.1} -> {:.1} MiB after the first minute ({:+.2} %), frames \
             simulated {} received {} recorded {} not recorded {} missing in the recording {}, \
             {} takeovers\n\
             minute  rss MiB  keys  key->sim p99 ms  >1ms  hop p99 ms  >1ms  hand-over  \
             redraw p99 ms  cpu  paint  fixed  cpu  steal %  others %  redraws  slowest key: to \
             wake, queued, update, send ms (behind a hand-over of)\n",
            self.seconds,
            self.rss_after_first_minute_mib,
            self.rss_end_mib,
            self.rss_growth_pct,
            self.frames_simulated,
            self.frames_received,
            self.frames_recorded,
            self.frames_not_recorded,
            self.frames_missing_in_recording,
            self.interventions,
        );
        for m in &self.minutes {
            let slowest = m.slowest_key.as_ref().map_or_else(String::new, |k| {
                format!(
                    "{:.3} {:.3} {:.3} {:.3}{}",
                    k.to_wake_ms,
                    k.queued_ms,
                    k.update_ms,
                    k.send_ms,
                    k.behind_handover_ms.map_or_else(String::new, |r| format!(" ({r:.3})"))
                )
            });
            let share = |f: fn(&MachineShares) -> f64| {
                m.machine.as_ref().map_or_else(|| "-".to_owned(), |s| format!("{:.1}", f(s)))
            };
            let _ = writeln!(
                out,
                "{:>6}  {:>7.1}  {:>4}  {:>15}  {:>4}  {:>10}  {:>4}  {:>9}  {:>13}  {:>5}  {:>5}  {:>5}  \
                 {:>5}  {:>7}  {:>8}  {:>7}  {slowest}",
                m.minute,
                m.rss_mib,
                m.key_samples,
                fmt(m.key_to_sim_ms_p99),
                m.keys_over_1ms,
                fmt(m.channel_hop_ms_p99),
                m.hops_over_1ms,
                fmt(m.handover_ms_p99),
                fmt(m.redraw_ms_p99),
                fmt(m.redraw_cpu_ms_p99),
                fmt(m.paint_ms_p99),
                fmt(m.fixed_redraw_ms_p99),
                fmt(m.fixed_redraw_cpu_ms_p99),
                share(|s| s.steal_pct),
                share(|s| s.other_processes_pct),
                m.redraws
            );
        }
        out
    }
}

/// Resident memory of this process, MiB.
fn rss_mib() -> f64 {
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    let pages: f64 = statm.split_whitespace().nth(1).and_then(|p| p.parse().ok()).unwrap_or(0.0);
    pages * 4096.0 / (1024.0 * 1024.0)
}

/// Drives for `seconds` (at least a minute) and reports.
pub fn run(seconds: f64) -> anyhow::Result<SoakReport> {
    let seconds = seconds.max(60.0);
    let workspace = super::recording::Scratch::new("soak");
    std::fs::create_dir_all(&workspace.0)?;
    let model = workspace.0.join("soak.safetensors");
    let (varmap, _) = PilotNet::seeded(11).context("a seeded PilotNet")?;
    Model::from_varmap(&varmap, ModelMeta::untrained())?.save(&model)?;
    let options = DriveOptions {
        model: Some(model),
        set_speed_mph: 20.0,
        ..DriveOptions::builtin("speedway", workspace.0.clone())
    };
    let samples: Arc<Mutex<Samples>> = Arc::default();
    let sampled = samples.clone();
    // The controls' samples have their room made resident up front, as the trace's have, so
    // that the measuring grows no memory: 10 keys and 4 fixed redraws a second, and a spare.
    let control = ChannelHop::start((seconds * 10.0) as usize)?;
    let hop = control.sender.clone();
    let fixed_samples = (seconds * 5.0) as usize;
    let fixed =
        RedrawControl::new(&options.track_in_world()?, SCREEN, Instant::now(), fixed_samples)?;
    let script =
        Box::new(move |events: EventSender| expert(&events, &hop, fixed, seconds, &sampled));
    let mut trace = Trace::timings_for(seconds);
    let app = super::drive::drive_scripted(&options, SCREEN, script, Some(&mut trace))?;
    let hops = control.stop()?;
    let session = crate::recording::Session::open(&recorded_session(&workspace.0)?)?;
    let samples = std::mem::take(
        &mut *samples.lock().map_err(|_| anyhow::anyhow!("the script thread panicked"))?,
    );
    if let Some(error) = &samples.control_error {
        anyhow::bail!("the soak's fixed redraw failed: {error}");
    }
    let minutes = per_minute(&trace, &hops, &samples);
    let rss = &samples.rss;
    let first = rss.first().copied().unwrap_or(f64::NAN);
    let end = rss.last().copied().unwrap_or(f64::NAN);
    Ok(SoakReport {
        seconds,
        rss_after_first_minute_mib: first,
        rss_end_mib: end,
        rss_growth_pct: 100.0 * (end - first) / first,
        frames_simulated: app.last_frame.as_ref().map_or(0, |f| f.frame.seq + 1),
        frames_received: app.timing.frames_received,
        frames_recorded: session.frames.len(),
        frames_not_recorded: trace.frames_not_recorded,
        frames_missing_in_recording: frames_missing(&session),
        interventions: app.control.interventions,
        minutes,
    })
}

/// The drive screen's size, cells.
const SCREEN: (u16, u16) = (100, 30);

/// What the script's thread samples for the report.
#[derive(Debug, Default)]
struct Samples {
    /// Resident memory at each minute's end, MiB.
    rss: Vec<f64>,
    /// The machine's CPU ticks at the start and at each minute's end.
    ticks: Vec<Option<CpuTicks>>,
    /// The fixed redraw's samples: when each finished, wall seconds.
    fixed_wall: Vec<(f64, f64)>,
    /// The same redraws' CPU seconds.
    fixed_cpu: Vec<(f64, f64)>,
    /// Why the fixed redraw stopped, if it failed.
    control_error: Option<String>,
}

/// The scripted expert: records, hands the car to the model, takes over every six seconds by
/// holding left then right for 0.8 s each (a terminal repeats a held key as presses, every
/// 33 ms here), so the hand-back follows after the quiet time; puts the car back on the line
/// each minute, draws the fixed redraw four times a second, samples the resident memory and
/// the machine's CPU ticks at each minute's end, and quits.
fn expert(
    events: &EventSender,
    hop: &std::sync::mpsc::Sender<Instant>,
    mut fixed: RedrawControl,
    seconds: f64,
    samples: &Mutex<Samples>,
) {
    let key = |c| Event::Input(Input::Key(KeyEvent::new(c, KeyModifiers::NONE)));
    let started = Instant::now();
    let mut ticks = vec![CpuTicks::now()];
    let mut rss = Vec::new();
    let mut control_error = None;
    // The model loads on the simulator's thread as the screen opens.
    std::thread::sleep(Duration::from_secs(2));
    events.send(key(KeyCode::Char('r')));
    events.send(key(KeyCode::Char(' ')));
    let mut next_takeover = TAKEOVER_EVERY_S;
    let mut next_minute = 60.0;
    let mut next_fixed = 0.0;
    loop {
        let t = started.elapsed().as_secs_f64();
        if t >= next_minute {
            rss.push(rss_mib());
            ticks.push(CpuTicks::now());
            events.send(key(KeyCode::Backspace));
            next_minute += 60.0;
        }
        if t >= seconds {
            break;
        }
        if t >= next_fixed && control_error.is_none() {
            control_error = fixed.sample().err().map(|e| format!("{e:#}"));
            next_fixed += 0.25;
        }
        if t >= next_takeover {
            for k in [KeyCode::Left, KeyCode::Right] {
                for _ in 0..HELD_KEY_REPEATS {
                    events.send(key(k));
                    let _ = hop.send(Instant::now());
                    std::thread::sleep(KEY_REPEAT);
                }
            }
            next_takeover += TAKEOVER_EVERY_S;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    if let Ok(mut samples) = samples.lock() {
        *samples = Samples {
            rss,
            ticks,
            fixed_wall: std::mem::take(&mut fixed.wall),
            fixed_cpu: std::mem::take(&mut fixed.cpu),
            control_error,
        };
    }
    events.send(key(KeyCode::Char('q')));
}

/// Takeovers start this often, seconds: the hand-back's two quiet seconds after the keys leave
/// the model over two seconds of each to drive.
const TAKEOVER_EVERY_S: f64 = 6.0;
/// A held key's repeats in a takeover, and their interval (a terminal's autorepeat rate). With
/// the takeovers above, about 480 keys a minute: a minute's 99th percentile is then its
/// fifth-slowest key, not its second, so it says something of the minute rather than of one
/// or two keys.
const HELD_KEY_REPEATS: usize = 24;
const KEY_REPEAT: Duration = Duration::from_millis(33);

/// The one session the run recorded.
fn recorded_session(workspace: &std::path::Path) -> anyhow::Result<PathBuf> {
    std::fs::read_dir(workspace)?
        .flatten()
        .map(|e| e.path())
        .find(|p| p.join(crate::recording::DRIVING_LOG).is_file())
        .context("the soak recorded no session")
}

/// Frames missing between consecutive recorded frames, from their frame times.
fn frames_missing(session: &crate::recording::Session) -> u64 {
    let rate_hz = session
        .info
        .as_ref()
        .and_then(|i| i.frame_rate_hz)
        .unwrap_or(crate::recording::reader::ASSUMED_RATE_HZ);
    let times: Vec<f64> = session.frames.iter().map(|f| f.t).collect();
    frames_missing_between(&times, rate_hz)
}

/// Frame periods skipped between consecutive times (a step of one period skips none).
fn frames_missing_between(times: &[f64], rate_hz: f64) -> u64 {
    times
        .windows(2)
        .map(|pair| {
            let periods = ((pair[1] - pair[0]) * rate_hz).round();
            if periods > 1.0 { periods as u64 - 1 } else { 0 }
        })
        .sum()
}

/// The control beside the run: each time the script sends a key it also sends the time down a
/// bare channel to a thread that blocks on it and notes how late each arrives, so both see the
/// same moments and the same number of samples.
struct ChannelHop {
    sender: std::sync::mpsc::Sender<Instant>,
    receiver: std::thread::JoinHandle<Vec<(f64, f64)>>,
}

impl ChannelHop {
    /// Starts the control with room for `capacity` samples.
    fn start(capacity: usize) -> anyhow::Result<Self> {
        let origin = Instant::now();
        let (sender, rx) = std::sync::mpsc::channel::<Instant>();
        let receiver = std::thread::Builder::new().name("soak-hop".into()).spawn(move || {
            let mut samples = resident_vec(capacity, (0.0, 0.0));
            for sent in rx {
                let late = sent.elapsed().as_secs_f64();
                samples.push((sent.saturating_duration_since(origin).as_secs_f64(), late));
            }
            samples
        })?;
        Ok(Self { sender, receiver })
    }

    /// Stops the control (once every clone of its sender is gone) and returns its samples:
    /// when each was sent and how late it arrived.
    fn stop(self) -> anyhow::Result<Vec<(f64, f64)>> {
        drop(self.sender);
        self.receiver.join().map_err(|_| anyhow::anyhow!("the control's thread panicked"))
    }
}

fn per_minute(trace: &Trace, hops: &[(f64, f64)], samples: &Samples) -> Vec<SoakMinute> {
    let p99 = |mut samples: Vec<f64>| {
        (!samples.is_empty()).then(|| super::percentile(&mut samples, 0.99) * 1e3)
    };
    let in_minute = |samples: &[(f64, f64)], m: usize| -> Vec<f64> {
        let (from, to) = (m as f64 * 60.0, (m + 1) as f64 * 60.0);
        samples.iter().filter(|(t, _)| (from..to).contains(t)).map(|(_, v)| *v).collect()
    };
    let keys: Vec<(f64, f64)> = trace.key_waits.iter().map(|w| (w.t, w.sent - w.t)).collect();
    let over_1ms = |samples: &[f64]| samples.iter().filter(|&&s| s > 1e-3).count();
    samples
        .rss
        .iter()
        .enumerate()
        .map(|(m, &rss_mib)| {
            let redraws = in_minute(&trace.redraws, m);
            let machine = match (samples.ticks.get(m), samples.ticks.get(m + 1)) {
                (Some(Some(start)), Some(Some(end))) => Some(start.shares_until(*end)),
                _ => None,
            };
            let (keys, hops) = (in_minute(&keys, m), in_minute(hops, m));
            SoakMinute {
                minute: m as u32 + 1,
                rss_mib,
                key_samples: keys.len(),
                keys_over_1ms: over_1ms(&keys),
                key_to_sim_ms_p99: p99(keys),
                redraws: redraws.len(),
                handover_ms_p99: p99(in_minute(&trace.handovers, m)),
                redraw_ms_p99: p99(redraws),
                redraw_cpu_ms_p99: p99(in_minute(&trace.redraw_cpu, m)),
                paint_ms_p99: p99(in_minute(&trace.paints, m)),
                fixed_redraw_ms_p99: p99(in_minute(&samples.fixed_wall, m)),
                fixed_redraw_cpu_ms_p99: p99(in_minute(&samples.fixed_cpu, m)),
                machine,
                hops_over_1ms: over_1ms(&hops),
                channel_hop_ms_p99: p99(hops),
                slowest_key: slowest_key(&trace.key_waits, m),
            }
        })
        .collect()
}

/// The slowest key of minute `m` (0-based), broken down.
fn slowest_key(waits: &[KeyWait], m: usize) -> Option<KeyBreakdown> {
    let (from, to) = (m as f64 * 60.0, (m + 1) as f64 * 60.0);
    waits
        .iter()
        .filter(|w| (from..to).contains(&w.t))
        .max_by(|a, b| (a.sent - a.t).total_cmp(&(b.sent - b.t)))
        .map(|w| KeyBreakdown {
            to_wake_ms: (w.woke - w.t).max(0.0) * 1e3,
            queued_ms: (w.dequeued - w.woke.max(w.t)) * 1e3,
            update_ms: (w.updated - w.dequeued) * 1e3,
            send_ms: (w.sent - w.updated) * 1e3,
            behind_handover_ms: w.behind_handover_s.map(|s| s * 1e3),
            queued_before: w.queued_before,
        })
}

#[cfg(test)]
mod tests {
    use super::frames_missing_between;

    #[test]
    fn missing_frames_are_counted_from_the_steps_in_frame_time() {
        let whole: Vec<f64> = (0..50).map(|i| f64::from(i) * 0.1).collect();
        assert_eq!(frames_missing_between(&whole, 10.0), 0);
        // Frames 10 and 30..33 gone.
        let torn: Vec<f64> = whole
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != 10 && !(30..33).contains(i))
            .map(|(_, t)| *t)
            .collect();
        assert_eq!(frames_missing_between(&torn, 10.0), 4);
        assert_eq!(frames_missing_between(&[], 10.0), 0);
    }
}
