//! The Zenoh configurations of both sides. A user's config file (`--zenoh-config`) is read
//! first and ours is laid over it: the mode, the endpoints given by flags, scouting (off: no
//! multicast, no gossip), TCP as the only link protocol (reliability is the link), a 2-second
//! lease and the usrpwd authentication always win; anything else (TLS files, buffer sizes,
//! interfaces) comes from the file.

use crate::relay_error::RelayError;
use std::path::Path;

use fleet_protocol::scenario::limits::MAX_SMALL_FILE_BYTES;
use fleet_protocol::scenario::read::read_bounded;
use thiserror::Error;
use zenoh::Config;

/// The user name a join presents (the password is the run's secret).
pub const JOIN_USER: &str = "fleet-join";
/// The bridge's default listening endpoint: a free port on loopback.
pub const DEFAULT_LISTEN: &str = "tcp/127.0.0.1:0";
/// Zenoh's lease (ms): a dead link is seen within it.
pub const LEASE_MS: u64 = 2000;

#[derive(Debug, Error)]
pub enum ConfigError {
    #[error("cannot read the Zenoh config file {path}: {reason}")]
    File { path: String, reason: String },
    /// The file itself (a FIFO, a device, too large, missing): the reader's message names it.
    #[error("--zenoh-config: {0}")]
    Unreadable(String),
    #[error("cannot set Zenoh config key {key} = {value}: {reason}")]
    Key {
        key: &'static str,
        value: String,
        reason: String,
    },
    #[error("{0:?} is not a Zenoh endpoint of the form tcp/HOST:PORT")]
    Endpoint(String),
}

/// The user's file, read as every file a user names is (a regular file, at most
/// [`MAX_SMALL_FILE_BYTES`], never blocking: a FIFO or `/dev/zero` is refused at once), then
/// parsed by its extension as Zenoh's own `Config::from_file` would (which reads any file
/// whole, blocking).
fn base(user_file: Option<&Path>) -> Result<Config, ConfigError> {
    let Some(path) = user_file else {
        return Ok(Config::default());
    };
    let fail = |reason: String| ConfigError::File {
        path: path.display().to_string(),
        reason: crate::errors::without_build_paths(&reason),
    };
    let text = read_bounded(path, MAX_SMALL_FILE_BYTES, "a Zenoh config")
        .map_err(|e| ConfigError::Unreadable(e.to_string()))?;
    if text.trim().is_empty() {
        return Err(fail("the file is empty".into()));
    }
    match path.extension().and_then(|e| e.to_str()) {
        Some("json" | "json5") => Config::from_json5(&text).map_err(|e| fail(e.to_string())),
        Some("yaml" | "yml") => {
            Config::from_deserializer(serde_yaml::Deserializer::from_str(&text)).map_err(|e| {
                fail(match e {
                    Ok(_) => "the configuration is invalid".into(),
                    Err(e) => format!("YAML error: {e}"),
                })
            })
        }
        _ => Err(fail(
            "not a .json, .json5, .yaml or .yml file (Zenoh tells the format by the extension)"
                .into(),
        )),
    }
}

/// Reads and parses a user's `--zenoh-config` file, as a run or a join will, before anything
/// starts: a file that cannot be used is the user's input to fix.
pub fn check_user_file(path: &Path) -> Result<(), ConfigError> {
    base(Some(path)).map(drop)
}

fn set(config: &mut Config, key: &'static str, value: String) -> Result<(), ConfigError> {
    config
        .insert_json5(key, &value)
        .map_err(|e| ConfigError::Key {
            key,
            value: value.clone(),
            reason: crate::errors::without_build_paths(&e.to_string()),
        })
}

fn json(s: &str) -> String {
    serde_json::to_string(s).expect("a string is JSON")
}

/// Checks an endpoint given on a command line: `tcp/` or `tls/`, then `HOST:PORT`.
pub fn check_endpoint(endpoint: &str) -> Result<(), ConfigError> {
    let rest = endpoint
        .strip_prefix("tcp/")
        .or_else(|| endpoint.strip_prefix("tls/"))
        .ok_or_else(|| ConfigError::Endpoint(endpoint.to_owned()))?;
    let (host, port) = rest
        .rsplit_once(':')
        .ok_or_else(|| ConfigError::Endpoint(endpoint.to_owned()))?;
    if host.is_empty() || port.parse::<u16>().is_err() {
        return Err(ConfigError::Endpoint(endpoint.to_owned()));
    }
    Ok(())
}

fn common(config: &mut Config, protocol: &str) -> Result<(), ConfigError> {
    set(config, "scouting/multicast/enabled", "false".into())?;
    set(config, "scouting/gossip/enabled", "false".into())?;
    set(
        config,
        "transport/link/protocols",
        format!("[{}]", json(protocol)),
    )?;
    set(config, "transport/link/tx/lease", LEASE_MS.to_string())?;
    set(config, "transport/link/tx/keep_alive", "4".into())?;
    set(config, "adminspace/enabled", "false".into())?;
    Ok(())
}

fn protocol_of(endpoint: &str) -> &str {
    endpoint.split('/').next().unwrap_or("tcp")
}

/// The bridge: a peer listening on `listen`, accepting the users of `users_file` (lines
/// `user:password`).
pub fn bridge_config(
    user_file: Option<&Path>,
    listen: &str,
    users_file: &Path,
) -> Result<Config, ConfigError> {
    check_endpoint(listen)?;
    let mut c = base(user_file)?;
    set(&mut c, "mode", json("peer"))?;
    set(&mut c, "listen/endpoints", format!("[{}]", json(listen)))?;
    set(&mut c, "listen/exit_on_failure", "true".into())?;
    set(&mut c, "connect/endpoints", "[]".into())?;
    set(
        &mut c,
        "open/return_conditions/connect_scouted",
        "false".into(),
    )?;
    common(&mut c, protocol_of(listen))?;
    set(
        &mut c,
        "transport/auth/usrpwd/dictionary_file",
        json(&users_file.display().to_string()),
    )?;
    Ok(c)
}

/// A join: a client connecting to `connect` within `timeout_ms`, presenting `secret_hex`.
pub fn join_config(
    user_file: Option<&Path>,
    connect: &str,
    secret_hex: &str,
    timeout_ms: u64,
) -> Result<Config, ConfigError> {
    check_endpoint(connect)?;
    let mut c = base(user_file)?;
    set(&mut c, "mode", json("client"))?;
    set(&mut c, "connect/endpoints", format!("[{}]", json(connect)))?;
    set(&mut c, "connect/timeout_ms", timeout_ms.to_string())?;
    set(&mut c, "connect/exit_on_failure", "true".into())?;
    set(&mut c, "listen/endpoints", "[]".into())?;
    common(&mut c, protocol_of(connect))?;
    set(&mut c, "transport/auth/usrpwd/user", json(JOIN_USER))?;
    set(&mut c, "transport/auth/usrpwd/password", json(secret_hex))?;
    Ok(c)
}

/// A publisher of relayed samples: blocking congestion control (Zenoh's default for puts is to
/// drop under congestion, and lockstep must never lose a sample; the link is TCP, so what is
/// put arrives, in order) and express (no batching delay).
pub fn reliable_publisher(
    session: &zenoh::Session,
    key: &str,
) -> Result<zenoh::pubsub::Publisher<'static>, RelayError> {
    use zenoh::Wait;
    session
        .declare_publisher(key.to_owned())
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .express(true)
        .wait()
        .map_err(RelayError::port(key, "publish"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn get(c: &Config, key: &str) -> String {
        c.get_json(key).unwrap()
    }

    #[test]
    fn the_bridge_listens_with_scouting_off_tcp_only_and_the_users_file() {
        let c = bridge_config(None, DEFAULT_LISTEN, Path::new("/r/x.zenoh-users")).unwrap();
        assert_eq!(get(&c, "mode"), r#""peer""#);
        assert_eq!(get(&c, "listen/endpoints"), r#"["tcp/127.0.0.1:0"]"#);
        assert_eq!(get(&c, "scouting/multicast/enabled"), "false");
        assert_eq!(get(&c, "scouting/gossip/enabled"), "false");
        assert_eq!(get(&c, "transport/link/protocols"), r#"["tcp"]"#);
        assert_eq!(get(&c, "transport/link/tx/lease"), "2000");
        assert_eq!(
            get(&c, "transport/auth/usrpwd/dictionary_file"),
            r#""/r/x.zenoh-users""#
        );
    }

    #[test]
    fn the_join_connects_as_a_client_with_the_secret() {
        let c = join_config(None, "tcp/127.0.0.1:7447", "ab", 5000).unwrap();
        assert_eq!(get(&c, "mode"), r#""client""#);
        assert_eq!(get(&c, "connect/endpoints"), r#"["tcp/127.0.0.1:7447"]"#);
        assert_eq!(get(&c, "connect/timeout_ms"), "5000");
        assert_eq!(get(&c, "transport/auth/usrpwd/user"), r#""fleet-join""#);
        assert_eq!(get(&c, "transport/auth/usrpwd/password"), r#""ab""#);
        assert_eq!(get(&c, "scouting/multicast/enabled"), "false");
    }

    #[test]
    fn a_user_file_is_read_first_and_ours_wins_where_we_say() {
        let dir = std::env::temp_dir().join(format!("fleet-zconf-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("z.json5");
        std::fs::write(
            &file,
            r#"{ scouting: { multicast: { enabled: true } }, queries_default_timeout: 1234 }"#,
        )
        .unwrap();
        let c = join_config(Some(&file), "tcp/h:1", "ab", 10).unwrap();
        assert_eq!(get(&c, "scouting/multicast/enabled"), "false");
        assert_eq!(get(&c, "queries_default_timeout"), "1234");
        let e = join_config(Some(&dir.join("none.json5")), "tcp/h:1", "ab", 10).unwrap_err();
        assert!(e.to_string().contains("none.json5"), "{e}");
        let yaml = dir.join("z.yaml");
        std::fs::write(&yaml, "queries_default_timeout: 4321\n").unwrap();
        let c = join_config(Some(&yaml), "tcp/h:1", "ab", 10).unwrap();
        assert_eq!(get(&c, "queries_default_timeout"), "4321");
        std::fs::write(dir.join("z.txt"), "{}").unwrap();
        let e = join_config(Some(&dir.join("z.txt")), "tcp/h:1", "ab", 10).unwrap_err();
        assert!(e.to_string().contains("extension"), "{e}");
        std::fs::write(&file, "{ not json").unwrap();
        let e = join_config(Some(&file), "tcp/h:1", "ab", 10)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("z.json5") && !e.contains(".cargo/registry"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_fifo_or_a_device_is_refused_at_once() {
        let dir = std::env::temp_dir().join(format!("fleet-zconf-fifo-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let fifo = dir.join("z.json5");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid C string and a mode.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = bridge_config(Some(&fifo), DEFAULT_LISTEN, Path::new("/r/u"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("a pipe (FIFO)"), "{e}");
        let e = join_config(Some(Path::new("/dev/zero")), "tcp/h:1", "ab", 10)
            .unwrap_err()
            .to_string();
        assert!(e.contains("a character device"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn endpoints_are_checked() {
        for good in ["tcp/127.0.0.1:0", "tcp/[::1]:7447", "tls/host.lan:1"] {
            check_endpoint(good).expect(good);
        }
        for bad in ["127.0.0.1:1", "udp/h:1", "tcp/h", "tcp/:1", "tcp/h:x"] {
            assert!(check_endpoint(bad).is_err(), "{bad}");
        }
    }
}
