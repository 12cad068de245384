//! The built-in simulator's link holds the speed a takeover (or the end of an evaluation) asks
//! for while the expert only steers, and gives the pedals back when told: the car itself, run
//! in real time on the link's thread, not the screen's bookkeeping.

use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use pitwall::link::embedded::{EmbeddedConfig, EmbeddedLink};
use pitwall::link::{LinkCommand, LinkEvent, SimLink};
use pitwall::sim::Controls;
use pitwall::sim::simulator::SimConfig;
use pitwall::sim::track::Track;

/// The speed of the next frame, mph.
fn next_speed(rx: &Receiver<LinkEvent>) -> f64 {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if let LinkEvent::Frame(f) = rx.recv_timeout(left).expect("frames keep coming") {
            return f.frame.speed_mph;
        }
    }
}

#[test]
fn a_held_speed_stays_within_2_mph_while_the_expert_only_steers() {
    let (tx, rx) = channel();
    let config = EmbeddedConfig {
        track: Track::builtin("speedway").unwrap(),
        sim: SimConfig { speed_cap_mph: 80.0, ..SimConfig::default() },
        set_speed_mph: 25.0,
        origin: Instant::now(),
        cores: pitwall::threads::cores_beside_loop(),
    };
    let mut link = EmbeddedLink::spawn(config, Box::new(move |e| drop(tx.send(e)))).unwrap();
    let throttle = Controls { throttle: 1.0, ..Controls::default() };
    link.send(LinkCommand::Expert { controls: throttle, input_t: None });
    while next_speed(&rx) < 40.0 {}
    // A takeover: the expert's pedals are at rest, the link holds 40 mph.
    link.send(LinkCommand::HoldSpeed(Some(40.0)));
    link.send(LinkCommand::Expert { controls: Controls::default(), input_t: None });
    let speeds: Vec<f64> = (0..40).map(|_| next_speed(&rx)).collect();
    // The first second settles from full throttle; then it holds.
    for (i, mph) in speeds.iter().enumerate().skip(10) {
        assert!((mph - 40.0).abs() < 2.0, "frame {i} at {mph:.1} mph: {speeds:?}");
    }
    // The pedals back: with none pressed the car coasts down.
    link.send(LinkCommand::HoldSpeed(None));
    let coasting: Vec<f64> = (0..30).map(|_| next_speed(&rx)).collect();
    assert!(coasting[29] < coasting[0] - 0.5, "coasts once released: {coasting:?}");
}
