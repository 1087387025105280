//! Scripted control of the viewer (`view --script FILE`), for tests and demos.
//! Each line is one command, run in order once the previous one is done:
//!
//! ```text
//! frames N            wait until N more frames have been shown
//! screenshot STEM     write STEM.png and STEM.exr, as the screenshot key does
//!                     (a name ending in .png or .exr is taken as given:
//!                     out.png writes out.png and out.exr)
//! window-shot FILE    write the next presented window image, UI included, as PNG
//! panel on|off        show or hide the settings panel (F1)
//! resize W H          ask the window for W×H pixels; done when the picture has that size
//! open PATH           open a scene or environment map, as dropping the file does
//! expect-error        fail unless an error dialog is up; then dismiss it
//! view NAME           show a debug view (names as in the panel, e.g. IN_VIEWZ)
//! split on|off        split screen against the noisy composition
//! mode realtime|reference   real-time frames, or the progressive reference
//! quit                close the viewer
//! ```
//! `#` starts a comment.
use super::ViewerError;
use std::path::{Path, PathBuf};

#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    Frames(u32),
    Screenshot(PathBuf),
    WindowShot(PathBuf),
    Panel(bool),
    Resize(u32, u32),
    Open(PathBuf),
    ExpectError,
    View(String),
    Split(bool),
    /// Reference mode on (true) or real-time frames.
    Reference(bool),
    Quit,
}

pub fn parse(text: &str, origin: &Path) -> Result<Vec<Command>, ViewerError> {
    let mut out = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let bad = |why: &str| {
            ViewerError::Script(format!("{}:{}: {why}: '{line}'", origin.display(), n + 1))
        };
        let (word, rest) = line.split_once(char::is_whitespace).unwrap_or((line, ""));
        let rest = rest.trim();
        let number = |s: &str| s.parse::<u32>().map_err(|_| bad("expected a whole number"));
        let cmd = match word {
            "frames" => Command::Frames(number(rest)?),
            "screenshot" if !rest.is_empty() => Command::Screenshot(screenshot_stem(rest)),
            "resize" => {
                let mut it = rest.split_whitespace();
                let (Some(w), Some(h), None) = (it.next(), it.next(), it.next()) else {
                    return Err(bad("expected: resize WIDTH HEIGHT"));
                };
                let (w, h) = (number(w)?, number(h)?);
                if w == 0 || h == 0 || w > 16384 || h > 16384 {
                    return Err(bad("size must be within 1..=16384"));
                }
                Command::Resize(w, h)
            }
            "window-shot" if !rest.is_empty() => Command::WindowShot(PathBuf::from(rest)),
            "panel" => match rest {
                "on" => Command::Panel(true),
                "off" => Command::Panel(false),
                _ => return Err(bad("expected: panel on|off")),
            },
            "open" if !rest.is_empty() => Command::Open(PathBuf::from(rest)),
            "expect-error" => Command::ExpectError,
            "view" if !rest.is_empty() => Command::View(rest.to_string()),
            "split" => match rest {
                "on" => Command::Split(true),
                "off" => Command::Split(false),
                _ => return Err(bad("expected: split on|off")),
            },
            "mode" => match rest {
                "realtime" => Command::Reference(false),
                "reference" => Command::Reference(true),
                _ => return Err(bad("expected: mode realtime|reference")),
            },
            "quit" => Command::Quit,
            _ => return Err(bad("unknown command or missing argument")),
        };
        out.push(cmd);
    }
    Ok(out)
}

/// The stem a screenshot's PNG and EXR are named from: `name` less its own
/// `.png` or `.exr` (any case), else `name` whole (`out.v2` stays).
fn screenshot_stem(name: &str) -> PathBuf {
    let path = PathBuf::from(name);
    match path.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("png") || e.eq_ignore_ascii_case("exr") => {
            path.with_extension("")
        }
        _ => path,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_command_and_names_the_bad_line() {
        let s = "frames 4\n# comment\nscreenshot out/a  # trailing\nresize 200 100\nopen x.glb\nexpect-error\nview IN_VIEWZ\nsplit on\nquit\n";
        let c = parse(s, Path::new("t.txt")).unwrap();
        assert_eq!(
            c,
            vec![
                Command::Frames(4),
                Command::Screenshot("out/a".into()),
                Command::Resize(200, 100),
                Command::Open("x.glb".into()),
                Command::ExpectError,
                Command::View("IN_VIEWZ".into()),
                Command::Split(true),
                Command::Quit
            ]
        );
        let e = parse("frames 2\nresize 0 10\n", Path::new("t.txt"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.txt:2") && e.contains("resize 0 10"), "{e}");
        assert!(parse("fly away", Path::new("t")).is_err());
        // A name with the picture's extension is taken as given.
        for (name, stem) in [("a.png", "a"), ("d/b.EXR", "d/b"), ("c.v2", "c.v2")] {
            let c = parse(&format!("screenshot {name}"), Path::new("t")).unwrap();
            assert_eq!(c, vec![Command::Screenshot(stem.into())], "{name}");
        }
        assert!(parse("frames -1", Path::new("t")).is_err());
    }
}
