//! `kiln view`: the web viewer (`viewer/`, three.js from npm) and one bake folder, served as
//! static files on 127.0.0.1.
//!
//! ## What is served
//! A [`Site`] maps URL paths to files under two roots and nowhere else:
//! - `/` → `viewer/index.html`, and `/<path>` → `viewer/<path>` (the page's module, the
//!   `MOZ_lightmap` plugin, `node_modules/three/…`);
//! - `/bake/<path>` → `DIR/<path>` (`report.json`, `scene.glb`, `photon/total-1.exr`, …).
//!
//! Paths are percent-decoded, then any `.` or `..` segment, backslash or NUL is refused
//! ([`Lookup::Forbidden`]), and the file found must still lie under its root once symbolic
//! links are resolved. Nothing is generated: the viewer reads `bake/report.json` to learn the
//! pages and methods, so the same files work from any static server (see the README).
//!
//! A [`Server`] answers GET and HEAD with HTTP/1.1, one request per connection (each on its
//! own thread, closed after the response), `Cache-Control: no-store` so that a new bake shows
//! on reload.

use crate::error::{Error, Result};
use crate::output::{occupant, Occupant, OutputError};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{Ipv4Addr, SocketAddr, TcpListener, TcpStream};
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

/// The viewer folder of the kiln source tree this binary was built from.
pub const VIEWER_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/viewer");

/// The file under the viewer folder whose presence shows that `npm ci` has run there.
const THREE_MODULE: &str = "node_modules/three/build/three.module.js";

/// URL prefix of the bake folder.
const BAKE_PREFIX: &str = "/bake/";

/// Longest request head (request line and headers) read, in bytes.
const MAX_REQUEST_HEAD: u64 = 16 * 1024;

/// How long a connection may take to send its request.
const REQUEST_TIMEOUT: Duration = Duration::from_secs(10);

/// The two folders `kiln view` serves, canonical.
#[derive(Clone, Debug)]
pub struct Site {
    /// The viewer: `index.html`, its module, the plugin and `node_modules/`.
    viewer: PathBuf,
    /// The bake folder.
    bake: PathBuf,
}

/// Where a URL path leads.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Lookup {
    /// A file under one of the site's roots.
    File(PathBuf),
    /// Nothing there (or a folder).
    NotFound,
    /// A path that tries to leave its root: a `.` or `..` segment, a backslash or NUL, a link
    /// to elsewhere, or a path that does not start with `/`.
    Forbidden,
}

impl Site {
    /// The site serving the viewer in `viewer` and the bake in `bake`.
    ///
    /// Fails with [`Error::Input`] naming `bake` when it is missing or is not a kiln bake (a
    /// folder whose `report.json` has kiln's `scene` and `atlas` fields), and naming
    /// `viewer/node_modules` when three.js is not installed there, with the command that
    /// installs it.
    pub fn new(viewer: &Path, bake: &Path) -> Result<Site> {
        let not_a_bake = |what: &str| {
            Error::input(
                bake,
                format!("{what} (`kiln bake [SCENE] [--out DIR]` makes one)"),
            )
        };
        match occupant(bake).map_err(|e| Error::unreadable(bake, OutputError::io(bake, e)))? {
            Occupant::KilnBake => {}
            Occupant::Nothing if !bake.exists() => return Err(not_a_bake("no such folder")),
            Occupant::Nothing => return Err(not_a_bake("empty folder, not a kiln bake")),
            Occupant::File => return Err(not_a_bake("a file, not a kiln bake folder")),
            Occupant::KilnShard => {
                return Err(Error::input(
                    bake,
                    "one shard of a bake, not a bake (`kiln merge` makes the bake from all \
                     of them)",
                ))
            }
            Occupant::ForeignFolder => {
                return Err(not_a_bake(
                    "not a kiln bake (no report.json with kiln's scene and atlas)",
                ))
            }
        }
        if !viewer.join(THREE_MODULE).is_file() {
            return Err(Error::input(
                &viewer.join("node_modules"),
                format!(
                    "three.js is not installed for the viewer: run `npm ci --prefix {}`",
                    shown_path(viewer).display()
                ),
            ));
        }
        let canonical = |path: &Path| {
            path.canonicalize()
                .map_err(|e| Error::unreadable(path, OutputError::io(path, e)))
        };
        Ok(Site {
            viewer: canonical(viewer)?,
            bake: canonical(bake)?,
        })
    }

    /// The bake folder served under `/bake/`.
    pub fn bake(&self) -> &Path {
        &self.bake
    }

    /// The viewer folder served under `/`.
    pub fn viewer(&self) -> &Path {
        &self.viewer
    }

    /// The file that URL path `url_path` (percent-encoded, without query) names.
    pub fn lookup(&self, url_path: &str) -> Lookup {
        let Some(decoded) = percent_decode(url_path) else {
            return Lookup::Forbidden;
        };
        let (root, rest) = match decoded.strip_prefix(BAKE_PREFIX) {
            Some(rest) => (&self.bake, rest),
            None => match decoded.strip_prefix('/') {
                Some(rest) => (&self.viewer, rest),
                None => return Lookup::Forbidden,
            },
        };
        let mut file = root.clone();
        for segment in rest.split('/').filter(|s| !s.is_empty()) {
            if segment == "." || segment == ".." || segment.contains(['\\', '\0']) {
                return Lookup::Forbidden;
            }
            file.push(segment);
        }
        if rest.is_empty() || rest.ends_with('/') {
            file.push("index.html");
        }
        // Every pushed segment is a plain name; a link may still lead out of the root.
        debug_assert!(file
            .components()
            .all(|c| !matches!(c, Component::ParentDir | Component::CurDir)));
        match file.canonicalize() {
            Ok(real) if !real.starts_with(root) => Lookup::Forbidden,
            Ok(real) if real.is_file() => Lookup::File(real),
            _ => Lookup::NotFound,
        }
    }
}

/// `Content-Type` for a served file, by its extension.
pub fn content_type(path: &Path) -> &'static str {
    let extension = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match extension.as_deref() {
        Some("html") => "text/html; charset=utf-8",
        Some("js" | "mjs") => "text/javascript; charset=utf-8",
        Some("css") => "text/css; charset=utf-8",
        Some("json" | "map") => "application/json",
        Some("md" | "txt") => "text/plain; charset=utf-8",
        Some("glb") => "model/gltf-binary",
        Some("gltf") => "model/gltf+json",
        Some("png") => "image/png",
        Some("svg") => "image/svg+xml",
        Some("jpg" | "jpeg") => "image/jpeg",
        Some("exr") => "image/x-exr",
        Some("wasm") => "application/wasm",
        _ => "application/octet-stream",
    }
}

/// A [`Site`] listening on 127.0.0.1.
pub struct Server {
    listener: TcpListener,
    site: Arc<Site>,
}

impl Server {
    /// Listens on 127.0.0.1:`port` (0: a free port the system picks).
    ///
    /// Fails with [`Error::Setting`] for `--port` when the port cannot be had (in use, or
    /// below 1024 without the right).
    pub fn bind(site: Site, port: u16) -> Result<Server> {
        let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, port)).map_err(|e| {
            Error::setting(
                "--port",
                format!("cannot listen on 127.0.0.1:{port}: {e} (--port 0 takes a free port)"),
            )
        })?;
        Ok(Server {
            listener,
            site: Arc::new(site),
        })
    }

    /// The address listened on.
    pub fn address(&self) -> SocketAddr {
        self.listener
            .local_addr()
            .expect("a bound listener has an address")
    }

    /// The viewer's URL: `http://127.0.0.1:<port>/`.
    pub fn url(&self) -> String {
        format!("http://{}/", self.address())
    }

    /// Answers requests until the process ends; each connection on its own thread.
    pub fn run(self) -> ! {
        loop {
            // A failed accept (the client gave up, too many open files) concerns one
            // connection only: keep serving.
            if let Ok((stream, _)) = self.listener.accept() {
                let site = Arc::clone(&self.site);
                std::thread::spawn(move || {
                    // A client that hangs up mid-response has nobody to tell.
                    let _ = respond(&site, stream);
                });
            }
        }
    }
}

/// An HTTP status with its reason phrase.
#[derive(Clone, Copy, Debug)]
struct Status(u16, &'static str);

const BAD_REQUEST: Status = Status(400, "Bad Request");
const FORBIDDEN: Status = Status(403, "Forbidden");
const NOT_FOUND: Status = Status(404, "Not Found");
const METHOD_NOT_ALLOWED: Status = Status(405, "Method Not Allowed");

/// Reads one request from `stream` and answers it.
fn respond(site: &Site, stream: TcpStream) -> std::io::Result<()> {
    stream.set_read_timeout(Some(REQUEST_TIMEOUT))?;
    let mut reader = BufReader::new(stream.try_clone()?.take(MAX_REQUEST_HEAD));
    let mut request_line = String::new();
    reader.read_line(&mut request_line)?;
    // The headers say nothing that matters to a static GET; read them so the client is not
    // cut off mid-send.
    let mut header = String::new();
    while reader.read_line(&mut header)? > 0 && !header.trim_end().is_empty() {
        header.clear();
    }
    let mut out = std::io::BufWriter::new(stream);
    let mut parts = request_line.split_whitespace();
    let (Some(method), Some(target)) = (parts.next(), parts.next()) else {
        return error_response(&mut out, BAD_REQUEST, "malformed request line");
    };
    let head_only = match method {
        "GET" => false,
        "HEAD" => true,
        _ => return error_response(&mut out, METHOD_NOT_ALLOWED, "GET and HEAD only"),
    };
    let url_path = target.split(['?', '#']).next().unwrap_or_default();
    let file = match site.lookup(url_path) {
        Lookup::File(file) => file,
        Lookup::NotFound => return error_response(&mut out, NOT_FOUND, "not found"),
        Lookup::Forbidden => {
            return error_response(&mut out, FORBIDDEN, "outside the viewer and the bake")
        }
    };
    let mut body = match std::fs::File::open(&file) {
        Ok(body) => body,
        Err(_) => return error_response(&mut out, NOT_FOUND, "cannot be read"),
    };
    let length = body.metadata()?.len();
    write_head(&mut out, Status(200, "OK"), content_type(&file), length)?;
    if !head_only {
        std::io::copy(&mut body, &mut out)?;
    }
    out.flush()
}

/// A plain-text error response.
fn error_response(out: &mut impl Write, status: Status, message: &str) -> std::io::Result<()> {
    let body = format!("{} {}: {message}\n", status.0, status.1);
    write_head(out, status, "text/plain; charset=utf-8", body.len() as u64)?;
    out.write_all(body.as_bytes())?;
    out.flush()
}

fn write_head(
    out: &mut impl Write,
    status: Status,
    content_type: &str,
    length: u64,
) -> std::io::Result<()> {
    write!(
        out,
        "HTTP/1.1 {} {}\r\nContent-Type: {content_type}\r\nContent-Length: {length}\r\n\
         Cache-Control: no-store\r\nConnection: close\r\n\r\n",
        status.0, status.1
    )
}

/// `%XX`-decoded `text`, or `None` when an escape is malformed or the result is not UTF-8.
fn percent_decode(text: &str) -> Option<String> {
    let bytes = text.as_bytes();
    let mut decoded = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes.get(i + 1..i + 3)?;
            if !hex.iter().all(u8::is_ascii_hexdigit) {
                return None;
            }
            decoded.push(u8::from_str_radix(std::str::from_utf8(hex).ok()?, 16).ok()?);
            i += 3;
        } else {
            decoded.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(decoded).ok()
}

/// `path` relative to the working folder when it lies under it (how a user would type it).
fn shown_path(path: &Path) -> PathBuf {
    std::env::current_dir()
        .ok()
        .and_then(|cwd| path.strip_prefix(cwd).ok().map(Path::to_path_buf))
        .unwrap_or_else(|| path.to_path_buf())
}
