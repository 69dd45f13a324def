//! The web viewer's files, served with a page that cannot phone home.
//!
//! rerun's prebuilt web viewer (the wasm in the published crate) sends usage reports to rerun's
//! servers and loads fonts and an examples list from the internet, whatever the SDK's features
//! (the browser test saw these requests). The station serves the same viewer from an archive of
//! its own whose page drops the font links and carries a Content-Security-Policy that lets the
//! page reach only its own server and the station's data stream: the browser itself refuses
//! every other request.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The files of the viewer (the names `re_web_viewer_server` reads from an archive).
const FILES: [&str; 8] = [
    "index.html",
    "favicon.ico",
    "apple-touch-icon.png",
    "sw.js",
    "re_viewer.js",
    "re_viewer_bg.wasm",
    "signed-in.html",
    "signed-out.html",
];

/// A failure to build the archive.
#[derive(Debug, thiserror::Error)]
pub enum AssetsError {
    #[error("the built-in viewer: {0}")]
    Builtin(String),
    #[error("{file}: {detail}")]
    Fetch { file: &'static str, detail: String },
    #[error("the page has no <head>: cannot add the content policy")]
    Page,
    #[error("{path}: {detail}")]
    Write { path: PathBuf, detail: String },
}

/// The path the viewer's server serves a file at.
fn url_path(file: &str) -> &str {
    file.strip_suffix(".html").filter(|f| f.starts_with("signed-")).unwrap_or(file)
}

/// The body of a `Transfer-Encoding: chunked` reply.
fn dechunk(mut body: &[u8]) -> Option<Vec<u8>> {
    let mut out = Vec::new();
    loop {
        let end = body.windows(2).position(|w| w == b"\r\n")?;
        let size = usize::from_str_radix(std::str::from_utf8(&body[..end]).ok()?.split(';').next()?.trim(), 16).ok()?;
        body = &body[end + 2..];
        if size == 0 {
            return Some(out);
        }
        out.extend_from_slice(body.get(..size)?);
        body = body.get(size + 2..)?;
    }
}

/// GET `file` from the built-in viewer's server at `addr` (HTTP/1.0: the server closes after the
/// body).
fn fetch(addr: &str, file: &'static str) -> Result<Vec<u8>, AssetsError> {
    let err = |detail: String| AssetsError::Fetch { file, detail };
    let mut s = std::net::TcpStream::connect(addr).map_err(|e| err(e.to_string()))?;
    s.set_read_timeout(Some(Duration::from_secs(10))).map_err(|e| err(e.to_string()))?;
    write!(s, "GET /{} HTTP/1.0\r\nHost: {addr}\r\n\r\n", url_path(file)).map_err(|e| err(e.to_string()))?;
    let mut reply = Vec::new();
    s.read_to_end(&mut reply).map_err(|e| err(e.to_string()))?;
    let split = reply.windows(4).position(|w| w == b"\r\n\r\n").ok_or_else(|| err("no HTTP header".into()))?;
    let head = String::from_utf8_lossy(&reply[..split]).to_string();
    if !head.lines().next().is_some_and(|l| l.contains(" 200")) {
        return Err(err(head.lines().next().unwrap_or_default().to_string()));
    }
    let body = &reply[split + 4..];
    let header = |name: &str| {
        head.lines().find_map(|l| l.split_once(':').filter(|(k, _)| k.eq_ignore_ascii_case(name)).map(|(_, v)| v.trim().to_string()))
    };
    let body = if header("transfer-encoding").is_some_and(|v| v.eq_ignore_ascii_case("chunked")) {
        dechunk(body).ok_or_else(|| err("a malformed chunked body".into()))?
    } else {
        body.to_vec()
    };
    if let Some(n) = header("rerun-final-length").and_then(|v| v.parse::<usize>().ok()) {
        if n != body.len() {
            return Err(err(format!("{} bytes, the server announced {n}", body.len())));
        }
    }
    Ok(body)
}

/// The page without its links to the internet and with a policy that allows only `self` and the
/// data stream at `stream_origin` (`http://HOST:PORT`).
pub fn patch_page(html: &str, stream_origin: &str) -> Result<String, AssetsError> {
    let kept: Vec<&str> = html.lines().collect();
    let mut out = String::new();
    let mut i = 0;
    while i < kept.len() {
        let line = kept[i];
        // The font links span a few lines each: `<link` ... `/>`.
        if line.trim_start().starts_with("<link") && !line.contains("favicon") && !line.contains("apple-touch-icon") {
            while i < kept.len() && !kept[i].contains("/>") && !kept[i].contains('>') {
                i += 1;
            }
            i += 1;
            continue;
        }
        out.push_str(line);
        out.push('\n');
        i += 1;
    }
    let ws = stream_origin.replacen("http://", "ws://", 1);
    let policy = format!(
        "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'self'; connect-src 'self' {stream_origin} {ws}; \
         script-src 'self' 'unsafe-inline' 'wasm-unsafe-eval'; style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; \
         font-src 'self' data:; worker-src 'self' blob:\" />"
    );
    let at = out.find("<head>").ok_or(AssetsError::Page)? + "<head>".len();
    out.insert_str(at, &format!("\n    {policy}"));
    Ok(out)
}

/// Writes the viewer's files, with the page patched for `stream_origin`, into a zip at `path`.
pub fn write_archive(path: &Path, stream_origin: &str) -> Result<(), AssetsError> {
    let builtin = rerun::serve_web_viewer(rerun::web_viewer::WebViewerConfig {
        bind_ip: "127.0.0.1".into(),
        web_port: 0.into(),
        open_browser: false,
        ..Default::default()
    })
    .map_err(|e| AssetsError::Builtin(e.to_string()))?;
    let addr = builtin.server_url().trim_start_matches("http://").trim_end_matches('/').to_string();
    let write_err = |detail: String| AssetsError::Write { path: path.to_path_buf(), detail };
    let file = std::fs::File::create(path).map_err(|e| write_err(e.to_string()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for name in FILES {
        let mut bytes = fetch(&addr, name)?;
        if name == "index.html" {
            bytes = patch_page(&String::from_utf8_lossy(&bytes), stream_origin)?.into_bytes();
        }
        zip.start_file(name, options).map_err(|e| write_err(e.to_string()))?;
        zip.write_all(&bytes).map_err(|e| write_err(e.to_string()))?;
    }
    zip.finish().map_err(|e| write_err(e.to_string()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunked_bodies_are_joined_and_truncated_ones_refused() {
        assert_eq!(dechunk(b"3\r\nabc\r\n2;x=1\r\nde\r\n0\r\n\r\n"), Some(b"abcde".to_vec()));
        assert_eq!(dechunk(b"5\r\nab"), None);
        assert_eq!(url_path("signed-in.html"), "signed-in");
        assert_eq!(url_path("index.html"), "index.html");
    }

    #[test]
    fn the_page_loses_its_font_links_and_gains_a_policy_naming_the_stream() {
        let page = "<html>\n  <head>\n    <link rel=\"icon\" href=\"favicon.ico\" />\n    <link rel=\"preconnect\" href=\"https://fonts.googleapis.com\" />\n    <link\n      href=\"https://fonts.googleapis.com/css2?family=Inter\"\n      rel=\"stylesheet\"\n    />\n    <title>Rerun Viewer</title>\n  </head>\n</html>\n";
        let p = patch_page(page, "http://127.0.0.1:9876").unwrap();
        assert!(!p.contains("googleapis"), "{p}");
        assert!(p.contains("favicon.ico") && p.contains("<title>Rerun Viewer</title>"), "{p}");
        assert!(p.contains("connect-src 'self' http://127.0.0.1:9876 ws://127.0.0.1:9876;"), "{p}");
        assert!(p.find("Content-Security-Policy").unwrap() > p.find("<head>").unwrap());
        assert!(matches!(patch_page("<html></html>", "http://x:1"), Err(AssetsError::Page)));
    }
}
