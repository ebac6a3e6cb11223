//! # Connecting to a NATS server
//!
//! A URL `nats://[user:password@ | token@]host:port` (or `tls://…`), an optional
//! credentials file (JWT + NKEY seed, as `nsc` writes them) and TLS files. The
//! credentials in the URL are passed as the client's credentials and never printed: a
//! message shows the URL without them. The first connection has a bounded timeout, so
//! an unreachable server is an error, not a hang; after that the client reconnects on
//! its own for as long as the server is away.

use std::path::PathBuf;
use std::time::Duration;

use async_nats::{Client, ConnectErrorKind, ConnectOptions};
use pgpe::{Error, Result};

/// How to reach the server. Errors name `--nats` (or the file's flag).
#[derive(Clone, Debug, PartialEq)]
pub struct NatsOptions {
    /// The server's URL, with credentials if it wants them.
    pub url: String,
    /// A credentials file (`--nats-creds`).
    pub creds: Option<PathBuf>,
    /// A root certificate to trust (`--nats-ca`); TLS is then required.
    pub ca: Option<PathBuf>,
    /// A client certificate and its key (`--nats-cert`, `--nats-key`).
    pub cert: Option<(PathBuf, PathBuf)>,
    /// How long the first connection may take (default: 5 s).
    pub timeout: Duration,
    /// The name the server shows for this client.
    pub name: String,
}

impl NatsOptions {
    /// Options for `url` with the defaults: no files, a 5 s timeout.
    pub fn new(url: impl Into<String>) -> Self {
        NatsOptions {
            url: url.into(),
            creds: None,
            ca: None,
            cert: None,
            timeout: Duration::from_secs(5),
            name: "pgpe".into(),
        }
    }
}

/// What a URL holds: the address without credentials, and the credentials.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Address {
    /// The URL without credentials (safe to print).
    pub shown: String,
    /// `user:password@`, or a token as `token@`.
    pub auth: Auth,
}

/// Credentials given in a URL.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Auth {
    None,
    Token(String),
    User(String, String),
}

/// Splits a NATS URL into what may be printed and its credentials. Schemes: `nats`,
/// `tls`; a URL without a scheme is `nats://`.
pub(crate) fn parse_url(text: &str) -> Result<Address> {
    let bad = |why: String| Error::invalid("--nats", why);
    let full = match text.contains("://") {
        true => text.to_string(),
        false => format!("nats://{text}"),
    };
    let mut url =
        url::Url::parse(&full).map_err(|e| bad(format!("{:?} is not a URL ({e})", shown(text))))?;
    if !matches!(url.scheme(), "nats" | "tls") {
        return Err(bad(format!(
            "the scheme must be nats:// or tls://, not {}://",
            url.scheme()
        )));
    }
    if url.host_str().is_none_or(str::is_empty) {
        return Err(bad(format!("{:?} names no host", shown(text))));
    }
    let decode = |s: &str| {
        percent_encoding::percent_decode_str(s)
            .decode_utf8_lossy()
            .into_owned()
    };
    let auth = match (url.username(), url.password()) {
        ("", None) => Auth::None,
        (token, None) => Auth::Token(decode(token)),
        (user, Some(pass)) => Auth::User(decode(user), decode(pass)),
    };
    let _ = url.set_username("");
    let _ = url.set_password(None);
    Ok(Address {
        shown: url.to_string().trim_end_matches('/').to_string(),
        auth,
    })
}

/// A URL as messages show it: without anything before an `@`.
fn shown(text: &str) -> String {
    match text.rsplit_once('@') {
        Some((head, tail)) => match head.split_once("://") {
            Some((scheme, _)) => format!("{scheme}://…@{tail}"),
            None => format!("…@{tail}"),
        },
        None => text.to_string(),
    }
}

/// The network runtime of a coordinator or a worker: two threads for the connection,
/// the episodes run elsewhere (the caller's threads, or blocking tasks).
pub(crate) fn runtime() -> Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| Error::Distributed {
            message: format!("cannot start the network runtime: {e}"),
        })
}

/// Connects, or says in one line why not (naming `--nats` and the URL without its
/// credentials): refused credentials, an unreachable server, a bad file.
pub async fn connect(opts: &NatsOptions) -> Result<Client> {
    let address = parse_url(&opts.url)?;
    let mut options = ConnectOptions::new()
        .name(&opts.name)
        .connection_timeout(opts.timeout)
        .request_timeout(Some(Duration::from_secs(10)))
        .max_reconnects(None);
    options = match address.auth.clone() {
        Auth::None => options,
        Auth::Token(t) => options.token(t),
        Auth::User(u, p) => options.user_and_password(u, p),
    };
    if let Some(path) = &opts.creds {
        options = options
            .credentials_file(path)
            .await
            .map_err(|e| Error::invalid("--nats-creds", format!("{}: {e}", path.display())))?;
    }
    if let Some(path) = &opts.ca {
        if !path.is_file() {
            return Err(Error::invalid(
                "--nats-ca",
                format!("{}: no such file", path.display()),
            ));
        }
        options = options
            .add_root_certificates(path.clone())
            .require_tls(true);
    }
    if let Some((cert, key)) = &opts.cert {
        for (flag, p) in [("--nats-cert", cert), ("--nats-key", key)] {
            if !p.is_file() {
                return Err(Error::invalid(
                    flag,
                    format!("{}: no such file", p.display()),
                ));
            }
        }
        options = options.add_client_certificate(cert.clone(), key.clone());
    }
    let connecting = options.connect(address.shown.as_str());
    // the client's own timeout covers one attempt; this bounds name resolution as well
    let limit = opts.timeout + Duration::from_secs(1);
    let result = tokio::time::timeout(limit, connecting).await;
    let why = match result {
        Ok(Ok(client)) => return Ok(client),
        Ok(Err(e)) => match e.kind() {
            ConnectErrorKind::AuthorizationViolation | ConnectErrorKind::Authentication => {
                "the server refused the credentials (authorization violation)".to_string()
            }
            ConnectErrorKind::TimedOut => format!("no answer within {:?}", opts.timeout),
            _ => e.to_string(),
        },
        Err(_) => format!("no answer within {:?}", opts.timeout),
    };
    Err(Error::invalid(
        "--nats",
        format!("cannot connect to {}: {why}", address.shown),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn credentials_are_split_off_the_url() {
        let a = parse_url("nats://s3cret@127.0.0.1:4222").unwrap();
        assert_eq!(a.shown, "nats://127.0.0.1:4222");
        assert_eq!(a.auth, Auth::Token("s3cret".into()));
        let a = parse_url("nats://ann:pa%40ss@host:1").unwrap();
        assert_eq!(a.shown, "nats://host:1");
        assert_eq!(a.auth, Auth::User("ann".into(), "pa@ss".into()));
        let a = parse_url("localhost:4222").unwrap();
        assert_eq!(
            (a.shown.as_str(), a.auth),
            ("nats://localhost:4222", Auth::None)
        );
        assert!(parse_url("tls://h:1").is_ok());
    }

    #[test]
    fn bad_urls_name_the_flag_and_hide_the_secret() {
        for text in ["http://h:1", "nats://", "nats://sec ret@h:x", "::"] {
            let e = parse_url(text).unwrap_err().to_string();
            assert!(e.contains("`--nats`"), "{e}");
            assert!(!e.contains("sec ret"), "{e}");
        }
    }

    #[tokio::test]
    async fn an_unreachable_server_is_an_error_within_the_timeout() {
        // a port nothing listens on: bind, read it, close
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let mut opts = NatsOptions::new(format!("nats://tok@127.0.0.1:{port}"));
        opts.timeout = Duration::from_millis(500);
        let start = std::time::Instant::now();
        let e = connect(&opts).await.unwrap_err().to_string();
        assert!(
            start.elapsed() < Duration::from_secs(3),
            "{:?}",
            start.elapsed()
        );
        assert!(
            e.contains("`--nats`") && e.contains("cannot connect"),
            "{e}"
        );
        assert!(!e.contains("tok@"), "{e}");
    }
}
