//! Every file a scene names is found and read here, and only here.
//!
//! A reference (a glTF buffer or image URI, an OBJ `mtllib`, an MTL `map_Kd`, a TOML
//! `mesh`) is a path relative to the file that names it. It must resolve, symbolic
//! links followed, inside the folder of the scene file the caller gave or a folder
//! of [`LoadOptions::allow_paths`](super::LoadOptions::allow_paths); absolute paths
//! and URI schemes other than `data:` are refused. The check happens before anything
//! is opened, and a file is read only up to its limit in [`ReadLimits`].

use super::bad;
use crate::error::{Error, Result};
use std::cell::Cell;
use std::io::Read;
use std::path::{Component, Path, PathBuf};

/// Limits on what a scene's files may make lightsum read, each checked before the
/// bytes are read or decoded. The defaults are the documented ones (the README's
/// table of limits).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReadLimits {
    /// Largest file (scene, buffer, MTL, nested scene), in bytes: 2 GiB.
    pub max_file_bytes: u64,
    /// Largest encoded image (a file, a data: URI's decoded bytes or a buffer view),
    /// in bytes: 256 MiB.
    pub max_image_bytes: u64,
    /// Longest `data:` URI, in bytes of its text: 512 MiB.
    pub max_data_uri_bytes: u64,
    /// Most bytes of files read for one scene, all files together: 4 GiB.
    pub max_total_bytes: u64,
    /// Most levels of scene files naming scene files (a TOML `mesh` that is a
    /// `.toml` naming another…): 8.
    pub max_nesting: usize,
}

impl Default for ReadLimits {
    fn default() -> Self {
        Self {
            max_file_bytes: super::MAX_FILE_BYTES,
            max_image_bytes: super::MAX_IMAGE_BYTES,
            max_data_uri_bytes: super::MAX_DATA_URI_BYTES,
            max_total_bytes: super::MAX_TOTAL_BYTES,
            max_nesting: super::MAX_NESTING,
        }
    }
}

/// Why a reference was not resolved.
#[derive(Debug)]
pub(crate) struct Unresolved {
    /// The message, naming the reference.
    pub(crate) reason: String,
    /// True where it lies inside but does not exist (or cannot be read); false where
    /// it was refused.
    pub(crate) missing: bool,
}

/// The folders a load may read from, and what it has read so far.
pub(crate) struct Sandbox {
    /// Canonical folders; the first is the scene file's own.
    roots: Vec<PathBuf>,
    pub(crate) limits: ReadLimits,
    total: Cell<u64>,
}

impl Sandbox {
    /// The sandbox of the scene file `scene`, widened by `allow`.
    pub(crate) fn new(scene: &Path, allow: &[PathBuf], limits: ReadLimits) -> Result<Self> {
        let folder = match scene.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let root = folder
            .canonicalize()
            .map_err(|e| bad(scene, "file", format!("cannot read: {e}")))?;
        let mut roots = vec![root];
        for dir in allow {
            let field = format!("--allow-path {}", dir.display());
            let c = dir
                .canonicalize()
                .map_err(|e| Error::invalid(&field, format!("cannot resolve: {e}")))?;
            if !c.is_dir() {
                return Err(Error::invalid(field, "is not a folder"));
            }
            roots.push(c);
        }
        Ok(Self {
            roots,
            limits,
            total: Cell::new(0),
        })
    }

    fn inside(&self, real: &Path) -> bool {
        self.roots.iter().any(|r| real.starts_with(r))
    }

    /// The real path of `reference`, a relative path (`shown` is how the file wrote
    /// it) named by a file whose folder is `base`'s; an error unless it lies inside.
    /// Nothing is opened. The error's reason names the reference.
    pub(crate) fn resolve(
        &self,
        base: &Path,
        shown: &str,
        reference: &str,
    ) -> Result<PathBuf, Unresolved> {
        let decoded = if shown == reference {
            String::new()
        } else {
            format!(" (decoded `{reference}`)")
        };
        let refuse = |reason: String| Unresolved {
            reason: format!("`{shown}`{decoded} {reason}"),
            missing: false,
        };
        if reference.is_empty() {
            return Err(refuse("is empty: it names no file".into()));
        }
        let relative = Path::new(reference);
        if relative.has_root() || relative.is_absolute() {
            return Err(refuse(format!(
                "is an absolute path: a scene file may name files only relative to \
                 itself, inside the scene's folder {}",
                self.roots[0].display()
            )));
        }
        let folder = match base.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let candidate = folder.join(relative);
        let (real, missing) = match candidate.canonicalize() {
            Ok(real) => (real, None),
            Err(e) => (lexical_real_path(&candidate), Some(e)),
        };
        if !self.inside(&real) {
            let others = if self.roots.len() > 1 {
                " and the folders of --allow-path"
            } else {
                ""
            };
            return Err(refuse(format!(
                "resolves to {}, outside the scene's folder {}{others} \
                 (--allow-path DIR allows another folder)",
                real.display(),
                self.roots[0].display()
            )));
        }
        match missing {
            None => Ok(real),
            Some(e) => Err(Unresolved {
                missing: true,
                ..refuse(format!("cannot be read: {} ({e})", candidate.display()))
            }),
        }
    }

    /// The bytes of `file` (a path [`Sandbox::resolve`] returned, or the scene file
    /// the caller gave), if it is a regular file of at most `limit` bytes and the
    /// load's total stays within its limit; the error is the reason alone.
    pub(crate) fn read(&self, file: &Path, limit: u64) -> Result<Vec<u8>, String> {
        let meta = std::fs::metadata(file).map_err(|e| format!("cannot read: {e}"))?;
        if !meta.is_file() {
            return Err("not a regular file".into());
        }
        let len = meta.len();
        if len > limit {
            return Err(format!("{len} bytes exceed the limit of {limit}"));
        }
        self.count(len)?;
        let f = std::fs::File::open(file).map_err(|e| format!("cannot read: {e}"))?;
        let mut data = Vec::with_capacity(len as usize);
        // A file that grows while it is read is cut at the limit, and refused.
        f.take(limit + 1)
            .read_to_end(&mut data)
            .map_err(|e| format!("cannot read: {e}"))?;
        if data.len() as u64 > limit {
            return Err(format!(
                "it grew past the limit of {limit} bytes while read"
            ));
        }
        Ok(data)
    }

    /// Adds `bytes` to what this load has read (or decoded from data: URIs).
    pub(crate) fn count(&self, bytes: u64) -> Result<(), String> {
        let total = self.total.get().saturating_add(bytes);
        if total > self.limits.max_total_bytes {
            return Err(format!(
                "the scene's files would add up to {total} bytes, over the limit of {} for \
                 one scene",
                self.limits.max_total_bytes
            ));
        }
        self.total.set(total);
        Ok(())
    }
}

/// Where `path`, which does not exist, would be: its longest existing ancestor's real
/// path, then the rest with `.` and `..` applied to the text.
fn lexical_real_path(path: &Path) -> PathBuf {
    let components: Vec<Component> = path.components().collect();
    for k in (0..=components.len()).rev() {
        let prefix: PathBuf = components[..k].iter().collect();
        let prefix = if prefix.as_os_str().is_empty() {
            PathBuf::from(".")
        } else {
            prefix
        };
        if let Ok(mut real) = prefix.canonicalize() {
            for c in &components[k..] {
                match c {
                    Component::ParentDir => {
                        real.pop();
                    }
                    Component::Normal(n) => real.push(n),
                    _ => {}
                }
            }
            return real;
        }
    }
    path.to_path_buf()
}

/// `%XX`-decoding of a URI's path, `None` unless it gives UTF-8.
pub(crate) fn percent_decode(uri: &str) -> Option<String> {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        match (
            bytes[i],
            bytes.get(i + 1).copied(),
            bytes.get(i + 2).copied(),
        ) {
            (b'%', Some(h), Some(l)) if hex(h).is_some() && hex(l).is_some() => {
                out.push((hex(h)? * 16 + hex(l)?) as u8);
                i += 3;
            }
            (b, _, _) => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8(out).ok()
}

/// The URI scheme of `uri` (RFC 3986: letters, digits, `+`, `-`, `.` before the
/// first `:`, starting with a letter), lower-cased; `None` for a relative reference.
pub(crate) fn uri_scheme(uri: &str) -> Option<String> {
    let (scheme, _) = uri.split_once(':')?;
    let mut chars = scheme.chars();
    let first = chars.next()?;
    (first.is_ascii_alphabetic()
        && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.')))
    .then(|| scheme.to_ascii_lowercase())
}

/// What an encoded texture failed on: a limit (always an error) or its encoding (an
/// OBJ skips such a texture with a warning).
#[derive(Debug)]
pub(crate) enum TextureError {
    Limit(String),
    Undecodable(String),
}

impl std::fmt::Display for TextureError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TextureError::Limit(s) | TextureError::Undecodable(s) => f.write_str(s),
        }
    }
}

/// Most bytes the image decoder may allocate for one texture: a 4,096² image of four
/// 32-bit float channels (the widest format lightsum decodes, EXR).
pub const MAX_IMAGE_DECODE_BYTES: u64 =
    crate::scene::MAX_TEXTURE_SIZE as u64 * crate::scene::MAX_TEXTURE_SIZE as u64 * 16;

/// Decodes an encoded texture in one of `formats`, identified by its first bytes:
/// the header's dimensions are checked against [`MAX_TEXTURE_SIZE`] before any pixel
/// is decoded, and the decoder runs under the image crate's [`image::Limits`] too.
///
/// [`MAX_TEXTURE_SIZE`]: crate::scene::MAX_TEXTURE_SIZE
pub(crate) fn decode_texture(
    bytes: &[u8],
    formats: &[image::ImageFormat],
) -> Result<image::RgbaImage, TextureError> {
    use crate::scene::MAX_TEXTURE_SIZE;
    let cursor = std::io::Cursor::new(bytes);
    let reader = image::ImageReader::new(cursor)
        .with_guessed_format()
        .map_err(|e| TextureError::Undecodable(e.to_string()))?;
    let names: Vec<&str> = formats.iter().map(|f| f.extensions_str()[0]).collect();
    let format = reader
        .format()
        .filter(|f| formats.contains(f))
        .ok_or_else(|| {
            TextureError::Undecodable(format!(
                "not an image lightsum reads ({})",
                names.join(", ")
            ))
        })?;
    let (w, h) = reader
        .into_dimensions()
        .map_err(|e| TextureError::Undecodable(format!("unreadable {format:?} header: {e}")))?;
    if w == 0 || h == 0 || w > MAX_TEXTURE_SIZE || h > MAX_TEXTURE_SIZE {
        return Err(TextureError::Limit(format!(
            "{w}x{h} (its header) is outside 1..={MAX_TEXTURE_SIZE} pixels per side"
        )));
    }
    decode_limited(bytes, format)
        .map(|img| img.to_rgba8())
        .map_err(|e| match e {
            image::ImageError::Limits(e) => TextureError::Limit(format!(
                "the image decoder's limits ({MAX_TEXTURE_SIZE} pixels per side, \
                 {MAX_IMAGE_DECODE_BYTES} bytes) refuse it: {e}"
            )),
            e => TextureError::Undecodable(e.to_string()),
        })
}

/// The decode itself, under the image crate's limits: the second wall behind the
/// header check.
fn decode_limited(
    bytes: &[u8],
    format: image::ImageFormat,
) -> image::ImageResult<image::DynamicImage> {
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(crate::scene::MAX_TEXTURE_SIZE);
    limits.max_image_height = Some(crate::scene::MAX_TEXTURE_SIZE);
    limits.max_alloc = Some(MAX_IMAGE_DECODE_BYTES);
    let mut reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
    reader.limits(limits);
    reader.decode()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn crc32(data: &[u8]) -> u32 {
        let mut crc = !0u32;
        for &b in data {
            crc ^= b as u32;
            for _ in 0..8 {
                crc = (crc >> 1) ^ (0xEDB8_8320 & (!(crc & 1)).wrapping_add(1));
            }
        }
        !crc
    }

    /// A PNG of 66 bytes whose header claims `w`×`h` RGBA pixels (and holds one byte).
    pub(crate) fn png_header(w: u32, h: u32) -> Vec<u8> {
        let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
        let mut chunk = b"IHDR".to_vec();
        chunk.extend_from_slice(&w.to_be_bytes());
        chunk.extend_from_slice(&h.to_be_bytes());
        chunk.extend_from_slice(&[8, 6, 0, 0, 0]);
        png.extend_from_slice(&13u32.to_be_bytes());
        png.extend_from_slice(&chunk);
        png.extend_from_slice(&crc32(&chunk).to_be_bytes());
        // The first pixel row's start (zlib of one zero byte): readers stop at IDAT.
        let idat = b"IDAT\x78\x9c\x63\x00\x00\x00\x01\x00\x01";
        png.extend_from_slice(&9u32.to_be_bytes());
        png.extend_from_slice(idat);
        png.extend_from_slice(&crc32(idat).to_be_bytes());
        png.extend_from_slice(&0u32.to_be_bytes());
        png.extend_from_slice(b"IEND");
        png.extend_from_slice(&crc32(b"IEND").to_be_bytes());
        png
    }

    #[test]
    fn the_header_check_refuses_a_huge_claim_before_decoding() {
        let e =
            decode_texture(&png_header(60_000, 60_000), &[image::ImageFormat::Png]).unwrap_err();
        assert!(
            matches!(&e, TextureError::Limit(s) if s.contains("60000x60000 (its header)")),
            "{e}"
        );
    }

    #[test]
    fn the_decoder_limits_are_a_second_wall() {
        // Past the header check (as if it were gone), the decoder's own limits refuse.
        let e = decode_limited(&png_header(60_000, 60_000), image::ImageFormat::Png).unwrap_err();
        assert!(matches!(e, image::ImageError::Limits(_)), "{e:?}");
        let e = decode_limited(&png_header(4_096, 4_097), image::ImageFormat::Png).unwrap_err();
        assert!(matches!(e, image::ImageError::Limits(_)), "{e:?}");
    }

    #[test]
    fn schemes_and_percent_decoding() {
        assert_eq!(uri_scheme("file:///etc/passwd").as_deref(), Some("file"));
        assert_eq!(uri_scheme("FILE:/etc/passwd").as_deref(), Some("file"));
        assert_eq!(uri_scheme("data:,x").as_deref(), Some("data"));
        assert_eq!(uri_scheme("a/b:c.bin"), None);
        assert_eq!(uri_scheme("buffer.bin"), None);
        assert_eq!(percent_decode("%2e%2E/x%20y.bin").unwrap(), "../x y.bin");
        assert_eq!(percent_decode("%ff"), None);
    }
}
