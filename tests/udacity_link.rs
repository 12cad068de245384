//! The Udacity link over real loopback sockets: pitwall's server against the built-in sim as
//! a Unity-style client, reconnects, the manual and watchdog paths, and hostile clients.

use std::net::{SocketAddr, TcpStream};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::sync::mpsc::{Receiver, channel};

use pitwall::link::udacity::client::{ClientConfig, ClientEvent, run_client};
use pitwall::link::udacity::wire::{self, Packet, Telemetry};
use pitwall::link::udacity::{ServerConfig, ServerEvent, UdacityServer};
use pitwall::sim::Controls;
use pitwall::sim::simulator::SimConfig;
use pitwall::sim::track::Track;
use tungstenite::Message;

const COMMAND: Controls = Controls { steering: 0.05, throttle: 0.6, brake: 0.0 };

fn server_on(port: u16) -> (UdacityServer, Receiver<ServerEvent>) {
    let listen = SocketAddr::from(([127, 0, 0, 1], port));
    server_with(ServerConfig { listen, ..ServerConfig::default() })
}

fn server_with(config: ServerConfig) -> (UdacityServer, Receiver<ServerEvent>) {
    let (tx, rx) = channel();
    let server = UdacityServer::spawn(
        config,
        Box::new(|_: &Telemetry| COMMAND),
        Box::new(move |e| drop(tx.send(e))),
    )
    .unwrap();
    (server, rx)
}

fn client_config(addr: SocketAddr, max: u64, reconnect: bool) -> ClientConfig {
    ClientConfig {
        url: format!("ws://{addr}"),
        track: Track::builtin("speedway").unwrap(),
        sim: SimConfig { speed_cap_mph: 40.0, ..SimConfig::default() },
        max_telemetry: Some(max),
        realtime: false,
        reconnect,
    }
}

#[test]
fn the_built_in_sim_drives_against_the_server_frame_by_frame() {
    let (server, events) = server_on(0);
    let config = client_config(server.local_addr(), 120, false);
    let mut steers = Vec::new();
    let report = run_client(&config, &AtomicBool::new(false), |e| {
        if let ClientEvent::Steer(c) = e {
            steers.push(c);
        }
    })
    .unwrap();
    drop(server);
    assert_eq!(report.connections, 1);
    assert_eq!(report.telemetry, 120);
    assert!(report.steers >= 115, "every telemetry but the last in flight is answered: {report:?}");
    assert!(
        steers.iter().all(
            |c| (c.steering - COMMAND.steering).abs() < 1e-9 && (c.throttle - 0.6).abs() < 1e-9
        )
    );
    let telemetry: Vec<Box<Telemetry>> = events
        .try_iter()
        .filter_map(|e| match e {
            ServerEvent::Telemetry { telemetry, .. } => Some(telemetry),
            _ => None,
        })
        .collect();
    assert!(telemetry.len() >= 115);
    let first = image::load_from_memory(&telemetry[0].jpeg).unwrap();
    assert_eq!((first.width(), first.height()), (320, 160), "the center camera goes out as JPEG");
    let last = telemetry.last().unwrap();
    assert!(
        last.speed_mph > 15.0,
        "the car accelerates under the server's throttle: {}",
        last.speed_mph
    );
    assert!(last.steering_deg > 0.0, "and steers as told: {}", last.steering_deg);
}

#[test]
fn the_client_reconnects_when_the_server_comes_back() {
    let (server, events) = server_on(0);
    let addr = server.local_addr();
    let config = client_config(addr, 400, true);
    let (tx, client_events) = channel();
    let stop = Arc::new(AtomicBool::new(false));
    let client = {
        let stop = stop.clone();
        std::thread::spawn(move || run_client(&config, &stop, move |e| drop(tx.send(e))).unwrap())
    };
    // Let some frames through, then take the server away and bring a new one up on the port.
    events.iter().filter(|e| matches!(e, ServerEvent::Telemetry { .. })).nth(30).unwrap();
    drop(server);
    client_events.iter().find(|e| matches!(e, ClientEvent::Disconnected(_))).unwrap();
    let (_again, events) = server_on(addr.port());
    assert!(matches!(events.recv().unwrap(), ServerEvent::Listening(_)));
    events.iter().filter(|e| matches!(e, ServerEvent::Telemetry { .. })).nth(30).unwrap();
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    let report = client.join().unwrap();
    assert!(report.connections >= 2, "{report:?}");
    assert!(report.steers >= 60, "{report:?}");
}

fn raw_client(
    addr: SocketAddr,
) -> tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<TcpStream>> {
    let (ws, _) =
        tungstenite::connect(format!("ws://{addr}/socket.io/?EIO=4&transport=websocket")).unwrap();
    ws
}

fn read_text(
    ws: &mut tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<TcpStream>>,
) -> String {
    loop {
        if let Message::Text(t) = ws.read().unwrap() {
            return t.as_str().to_owned();
        }
    }
}

#[test]
fn handshake_manual_watchdog_and_ping() {
    let (server, events) = server_on(0);
    let mut ws = raw_client(server.local_addr());
    assert!(matches!(wire::parse(&read_text(&mut ws)), Ok(Packet::Open(_))));
    assert_eq!(read_text(&mut ws), "40");
    ws.send(Message::text("2")).unwrap();
    assert_eq!(read_text(&mut ws), "3");
    ws.send(Message::text(wire::NULL_TELEMETRY)).unwrap();
    assert_eq!(read_text(&mut ws), wire::MANUAL, "null telemetry is answered with manual");
    // Now say nothing: the watchdog restarts the loop with a manual.
    assert_eq!(read_text(&mut ws), wire::MANUAL);
    // Both are reported (the server may report just after writing): wait for them in order.
    let mut seen = events.iter();
    assert!(seen.any(|e| e == ServerEvent::Manual));
    assert!(seen.any(|e| e == ServerEvent::Watchdog));
}

#[test]
fn telemetry_in_fragments_written_as_the_unity_sim_writes_them_is_answered() {
    let (server, _events) = server_on(0);
    let stream = TcpStream::connect(server.local_addr()).unwrap();
    // websocket-sharp leaves Nagle's algorithm on and writes each fragment on its own.
    stream.set_nodelay(false).unwrap();
    let config = tungstenite::protocol::WebSocketConfig::default().write_buffer_size(0);
    let url = format!("ws://{}/socket.io/?EIO=4&transport=websocket", server.local_addr());
    // A message that gets no answer fails the test instead of hanging it.
    stream.set_read_timeout(Some(std::time::Duration::from_secs(10))).unwrap();
    let (mut ws, _) = tungstenite::client::client_with_config(url, stream, Some(config)).unwrap();
    let pixels: Vec<u8> = (0..320 * 160 * 3u32).map(|i| (i * 7 % 251) as u8).collect();
    let jpeg = pitwall::sim::camera::encode_jpeg(&pixels, 320, 160);
    let message =
        wire::telemetry(&Telemetry { steering_deg: 2.0, throttle: 0.4, speed_mph: 31.0, jpeg });
    assert!(message.len() > 10 * pitwall::bench::unity_link::FRAGMENT_BYTES);
    for _ in 0..3 {
        pitwall::bench::unity_link::send_fragmented(&mut ws, &message).unwrap();
        let steer = loop {
            if let Message::Text(t) = ws.read().unwrap()
                && let Ok(Packet::Steer(c)) = wire::parse(t.as_str())
            {
                break c;
            }
        };
        assert!((steer.steering - COMMAND.steering).abs() < 1e-3, "{steer:?}");
        assert!((steer.throttle - COMMAND.throttle).abs() < 1e-3, "{steer:?}");
    }
}

#[test]
fn hostile_clients_do_not_stop_the_server() {
    let (server, events) = server_with(ServerConfig {
        listen: SocketAddr::from(([127, 0, 0, 1], 0)),
        max_message_bytes: 64 * 1024,
        ..ServerConfig::default()
    });
    let addr = server.local_addr();
    // A client that connects and says nothing, and one that speaks no WebSocket at all.
    let _silent = TcpStream::connect(addr).unwrap();
    {
        use std::io::Write as _;
        let mut junk = TcpStream::connect(addr).unwrap();
        junk.write_all(b"GET / HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
    }
    // A client that stops in the middle of a frame.
    {
        use std::io::Write as _;
        let mut torn = raw_client(addr);
        read_text(&mut torn);
        if let tungstenite::stream::MaybeTlsStream::Plain(tcp) = torn.get_mut() {
            // A masked text frame announcing 300 bytes, then 7 of them.
            tcp.write_all(&[0x81, 0xFE, 0x01, 0x2C, 1, 2, 3, 4, b'4', b'2', b'[']).unwrap();
        }
    }
    let mut ws = raw_client(addr);
    read_text(&mut ws);
    read_text(&mut ws);
    for bad in ["", "xyz", "42[", r#"42["telemetry",{"speed":"fast"}]"#, "42[1]"] {
        ws.send(Message::text(bad)).unwrap();
    }
    ws.send(Message::binary(vec![1u8, 2, 3])).unwrap();
    ws.send(Message::text("2probe")).unwrap();
    assert_eq!(read_text(&mut ws), "3probe", "still serving after garbage");
    // A huge message closes only that connection.
    let huge = format!("42[\"telemetry\",{{\"image\":\"{}\"}}]", "A".repeat(200_000));
    let _ = ws.send(Message::text(huge));
    let closed = (0..50).any(|_| matches!(ws.read(), Err(_) | Ok(Message::Close(_))));
    assert!(closed, "the oversized message ends that connection");
    let garbage = events.try_iter().filter(|e| matches!(e, ServerEvent::Garbage(_))).count();
    assert!(garbage >= 6, "each bad message is reported ({garbage})");
    // A well-behaved sim is served afterwards.
    let report =
        run_client(&client_config(addr, 20, false), &AtomicBool::new(false), |_| {}).unwrap();
    assert!(report.steers >= 15, "{report:?}");
}

/// The drive screen's Unity link: the built-in sim plays the Unity sim, connects, and is
/// steered by the expert's command; frames come back center-only, without ground truth, and
/// the speed cap cuts throttle.
#[test]
fn the_drive_screens_unity_link_answers_with_the_experts_command() {
    use pitwall::link::unity::UnityLink;
    use pitwall::link::{LinkCommand, LinkEvent as DriveEvent, SimLink};

    let (tx, frames) = channel();
    let origin = std::time::Instant::now();
    let mut link = UnityLink::spawn(
        SocketAddr::from(([127, 0, 0, 1], 0)),
        8.0,
        25.0,
        origin,
        Box::new(move |e| drop(tx.send(e))),
    )
    .unwrap();
    let expert = Controls { steering: -0.3, throttle: 0.8, brake: 0.0 };
    link.send(LinkCommand::Expert { controls: expert, input_t: Some(0.0) });
    let config = client_config(link.local_addr(), 60, false);
    let mut steers = Vec::new();
    run_client(&config, &AtomicBool::new(false), |e| {
        if let ClientEvent::Steer(c) = e {
            steers.push(c);
        }
    })
    .unwrap();
    assert!(steers.len() >= 50, "{} steers", steers.len());
    assert!(
        steers.iter().all(|c| (c.steering - expert.steering).abs() < 1e-6),
        "the expert steers"
    );
    let link_frames: Vec<_> = frames
        .try_iter()
        .filter_map(|e| match e {
            DriveEvent::Frame(f) => Some(f),
            _ => None,
        })
        .collect();
    assert!(link_frames.len() >= 50);
    for f in &link_frames {
        assert!(f.frame.truth.is_none(), "the Unity sim sends no truth");
        let center = f.frame.cameras.center.as_ref().expect("center camera decoded");
        assert_eq!((center.width, center.height), (320, 160));
        assert!(f.frame.cameras.left.is_none() && f.frame.cameras.right.is_none());
    }
    assert!(
        link_frames.iter().any(|f| f.input_latency_s.is_some()),
        "the command's latency is reported"
    );
    let fast = link_frames.iter().filter(|f| f.frame.speed_mph > 8.0).collect::<Vec<_>>();
    assert!(!fast.is_empty(), "the car got past the cap");
    assert!(fast.iter().all(|f| f.executed.throttle == 0.0), "no throttle above the speed cap");
    assert!(link_frames.iter().any(|f| f.executed.throttle == 0.8), "full command below the cap");
}

#[test]
fn the_drive_screens_unity_link_loads_a_model_on_its_own_thread_and_lets_it_drive() {
    use pitwall::link::unity::UnityLink;
    use pitwall::link::{DrivenBy, LinkCommand, LinkEvent as DriveEvent, SimLink};
    use pitwall::model::{Model, ModelMeta, PilotNet};

    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("seeded.safetensors");
    let (varmap, _) = PilotNet::seeded(7).unwrap();
    Model::from_varmap(&varmap, ModelMeta::untrained()).unwrap().save(&model).unwrap();
    let (tx, events) = channel();
    let mut link = UnityLink::spawn(
        SocketAddr::from(([127, 0, 0, 1], 0)),
        30.0,
        20.0,
        std::time::Instant::now(),
        Box::new(move |e| {
            let thread = std::thread::current().name().unwrap_or_default().to_owned();
            drop(tx.send((thread, e)));
        }),
    )
    .unwrap();
    link.send(LinkCommand::LoadModel(model.clone()));
    let loaded = events
        .iter()
        .find(|(_, e)| matches!(e, DriveEvent::ModelLoaded { .. } | DriveEvent::Error(_)))
        .expect("the link answers the load");
    assert!(
        matches!(&loaded, (thread, DriveEvent::ModelLoaded { path, .. })
            if thread == "model-loader" && *path == model),
        "loaded on the model-loader thread, not the caller's: {loaded:?}"
    );
    link.send(LinkCommand::DriveBy(DrivenBy::Pilot));
    let config = client_config(link.local_addr(), 30, false);
    let mut steers = Vec::new();
    run_client(&config, &AtomicBool::new(false), |e| {
        if let ClientEvent::Steer(c) = e {
            steers.push(c.steering);
        }
    })
    .unwrap();
    let decided: Vec<f64> = events
        .try_iter()
        .filter_map(|(_, e)| match e {
            DriveEvent::Decision { decision, .. } => Some(decision.controls.steering),
            _ => None,
        })
        .collect();
    assert!(
        steers.len() >= 25 && decided.len() >= 25,
        "{} steers, {} decisions",
        steers.len(),
        decided.len()
    );
    assert!(
        steers.iter().all(|s| decided.iter().any(|d| (d - s).abs() < 1e-4)),
        "every answer is a decision of the model: {steers:?} {decided:?}"
    );
}
