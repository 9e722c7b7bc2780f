//! MAVLink 2 signing keys: the 32-byte secret shared by the companion, the
//! autopilot and the ground station, and the link id our signatures carry.
//!
//! A key file holds the secret as 64 hex digits (surrounding whitespace,
//! such as a trailing newline, is ignored), or is a binary file of exactly
//! the 32 bytes.
//!
//! # Where the key comes from
//!
//! MAVLink signing has no key exchange: the same 32 bytes are installed in
//! every party (an autopilot receives its key with `SETUP_SIGNING`, over a
//! trusted link such as USB). Ground stations derive the 32 bytes from a
//! passphrase: MAVProxy's `signing setup PASSPHRASE` uses
//! SHA-256(passphrase), so the hex for our key file is
//!
//! ```text
//! python3 -c "import hashlib;print(hashlib.sha256(b'PASSPHRASE').hexdigest())" > key.hex
//! ```
//!
//! Other ground stations (QGroundControl, Mission Planner) have their own
//! passphrase dialogs; whatever they derive, it is the same 32 bytes that
//! must go in the file, so check how yours derives them before relying on
//! the SHA-256 recipe above.

use std::fmt;
use std::io::Read;
use std::path::Path;

/// The largest key file [`SigningKey::load`] reads: a key is 64 hex digits,
/// so anything much longer is the wrong file (and is not read whole).
pub const MAX_KEY_FILE_BYTES: u64 = 4096;

/// The length of a MAVLink 2 signing secret, in bytes.
pub const SECRET_BYTES: usize = 32;

/// Why a signing key could not be read, in one line (never the secret).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{reason}")]
pub struct SigningKeyError {
    /// What was wrong: `"expected 64 hex digits (a 32-byte key), got 12
    /// characters"`, or for a file its path and reason.
    pub reason: String,
}

impl SigningKeyError {
    fn new(reason: impl Into<String>) -> Self {
        Self {
            reason: reason.into(),
        }
    }
}

/// A MAVLink 2 signing key: the shared 32-byte secret and the link id put
/// in our outgoing signatures (0 unless set with
/// [`with_link_id`](Self::with_link_id)).
///
/// Its `Debug` output never shows the secret:
///
/// ```
/// use wellclear_mavlink::signing::SigningKey;
/// let key = SigningKey::from_bytes([7; 32]).with_link_id(2);
/// assert_eq!(format!("{key:?}"), "SigningKey { link_id: 2, secret: <redacted> }");
/// ```
#[derive(Clone, PartialEq, Eq)]
pub struct SigningKey {
    secret: [u8; SECRET_BYTES],
    link_id: u8,
}

impl SigningKey {
    /// The key from 64 hex digits (either case); whitespace around them is
    /// ignored, whitespace inside is not.
    ///
    /// ```
    /// use wellclear_mavlink::signing::SigningKey;
    /// let hex = "00".repeat(31) + "ff\n";
    /// assert_eq!(SigningKey::from_hex(&hex)?.secret()[31], 255);
    /// assert_eq!(
    ///     SigningKey::from_hex("0123456789ab").unwrap_err().reason,
    ///     "expected 64 hex digits (a 32-byte key), got 12 characters"
    /// );
    /// # Ok::<(), wellclear_mavlink::signing::SigningKeyError>(())
    /// ```
    ///
    /// # Errors
    /// [`SigningKeyError`] if the text is not 64 characters long once
    /// trimmed, or one of them is not a hex digit (its 1-based position is
    /// given, not the character).
    pub fn from_hex(text: &str) -> Result<Self, SigningKeyError> {
        let text = text.trim();
        let count = text.chars().count();
        if count != 2 * SECRET_BYTES {
            return Err(SigningKeyError::new(format!(
                "expected {} hex digits (a {SECRET_BYTES}-byte key), got {count} characters",
                2 * SECRET_BYTES
            )));
        }
        let mut secret = [0u8; SECRET_BYTES];
        let mut high = 0u8;
        for (index, c) in text.chars().enumerate() {
            let Some(digit) = c.to_digit(16) else {
                return Err(SigningKeyError::new(format!(
                    "not hex at character {}",
                    index + 1
                )));
            };
            // to_digit(16) is below 16, so the cast is exact.
            let digit = digit as u8;
            if index % 2 == 0 {
                high = digit;
            } else {
                secret[index / 2] = high << 4 | digit;
            }
        }
        Ok(Self::from_bytes(secret))
    }

    /// Reads a key file: 64 hex digits (as [`from_hex`](Self::from_hex)), or
    /// exactly 32 bytes of binary key. At most [`MAX_KEY_FILE_BYTES`] are
    /// read.
    ///
    /// # Errors
    /// [`SigningKeyError`] naming the path: the file cannot be read, is
    /// larger than [`MAX_KEY_FILE_BYTES`], or holds no key.
    pub fn load(path: &Path) -> Result<Self, SigningKeyError> {
        let fail = |reason: String| {
            SigningKeyError::new(format!("signing key {}: {reason}", path.display()))
        };
        let file = std::fs::File::open(path).map_err(|err| fail(err.to_string()))?;
        let mut bytes = Vec::new();
        // One byte more than the limit tells an over-long file from one at it.
        file.take(MAX_KEY_FILE_BYTES + 1)
            .read_to_end(&mut bytes)
            .map_err(|err| fail(err.to_string()))?;
        if bytes.len() as u64 > MAX_KEY_FILE_BYTES {
            return Err(fail(format!(
                "larger than {MAX_KEY_FILE_BYTES} bytes; a key file holds 64 hex digits"
            )));
        }
        Self::from_file_bytes(&bytes).map_err(|err| fail(err.reason))
    }

    /// A key file's content: binary when it is 32 bytes that are not all
    /// hex digits or whitespace (a random key is that with probability
    /// (22/256)^32 ≈ 1e-34), else text.
    fn from_file_bytes(bytes: &[u8]) -> Result<Self, SigningKeyError> {
        let textual = |b: &u8| b.is_ascii_hexdigit() || b.is_ascii_whitespace();
        if let Ok(secret) = <[u8; SECRET_BYTES]>::try_from(bytes)
            && !bytes.iter().all(textual)
        {
            return Ok(Self::from_bytes(secret));
        }
        let text = std::str::from_utf8(bytes).map_err(|_| {
            SigningKeyError::new(format!(
                "neither 64 hex digits nor a {SECRET_BYTES}-byte binary key ({} bytes, not text)",
                bytes.len()
            ))
        })?;
        Self::from_hex(text)
    }

    /// The key of these 32 bytes, link id 0.
    pub fn from_bytes(secret: [u8; SECRET_BYTES]) -> Self {
        Self { secret, link_id: 0 }
    }

    /// The same key, with `link_id` in our outgoing signatures (MAVLink
    /// tells the links of one system apart by it; the receiver keeps one
    /// replay timestamp per link id, system and component).
    pub fn with_link_id(self, link_id: u8) -> Self {
        Self { link_id, ..self }
    }

    /// The link id of our outgoing signatures.
    pub fn link_id(&self) -> u8 {
        self.link_id
    }

    /// The shared secret.
    pub fn secret(&self) -> &[u8; SECRET_BYTES] {
        &self.secret
    }
}

impl fmt::Debug for SigningKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SigningKey")
            .field("link_id", &self.link_id)
            .field("secret", &format_args!("<redacted>"))
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use std::io::Write;

    use super::*;

    const HEX: &str = "000102030405060708090a0b0c0d0e0f101112131415161718191A1B1C1D1E1F";

    fn counting() -> [u8; 32] {
        std::array::from_fn(|i| i as u8)
    }

    #[test]
    fn hex_parses_either_case_and_ignores_surrounding_whitespace() {
        let key = SigningKey::from_hex(&format!("  {HEX}\r\n")).unwrap();
        assert_eq!(key.secret(), &counting());
        assert_eq!(key.link_id(), 0);
        assert_eq!(key, SigningKey::from_bytes(counting()));
    }

    #[test]
    fn hex_errors_say_why() {
        let err = SigningKey::from_hex("0123456789ab").unwrap_err();
        assert_eq!(
            err.reason,
            "expected 64 hex digits (a 32-byte key), got 12 characters"
        );
        let bad = format!("0123g{}", &HEX[5..]);
        assert_eq!(
            SigningKey::from_hex(&bad).unwrap_err().reason,
            "not hex at character 5"
        );
        // Whitespace inside the digits is not ignored.
        let spaced = format!("{} {}", &HEX[..32], &HEX[33..]);
        assert_eq!(
            SigningKey::from_hex(&spaced).unwrap_err().reason,
            "not hex at character 33"
        );
        // Characters, not bytes, are counted.
        let wide = format!("é{}", &HEX[1..]);
        assert_eq!(
            SigningKey::from_hex(&wide).unwrap_err().reason,
            "not hex at character 1"
        );
        assert!(SigningKey::from_hex("").is_err());
    }

    #[test]
    fn mavproxy_passphrase_hex_is_accepted() {
        // hashlib.sha256(b'PASS').hexdigest(), computed once with Python.
        let hex = "2f9acb02faa121bb2a3621951f57b4c690655337edee2e5ac350be2b3be88ea8";
        let key = SigningKey::from_hex(hex).unwrap();
        assert_eq!(key.secret()[..3], [0x2f, 0x9a, 0xcb]);
        assert_eq!(key.secret()[31], 0xa8);
    }

    #[test]
    fn debug_hides_the_secret() {
        let key = SigningKey::from_bytes([0xab; 32]).with_link_id(3);
        let text = format!("{key:?}");
        assert_eq!(text, "SigningKey { link_id: 3, secret: <redacted> }");
        assert!(!text.contains("ab"), "{text}");
        assert!(!format!("{key:#?}").contains("171"));
    }

    #[test]
    fn with_link_id_keeps_the_secret() {
        let key = SigningKey::from_bytes(counting()).with_link_id(9);
        assert_eq!(key.link_id(), 9);
        assert_eq!(key.secret(), &counting());
        assert_ne!(key, SigningKey::from_bytes(counting()));
    }

    fn file_with(bytes: &[u8]) -> tempfile::NamedTempFile {
        let mut file = tempfile::NamedTempFile::new().unwrap();
        file.write_all(bytes).unwrap();
        file.flush().unwrap();
        file
    }

    #[test]
    fn load_reads_hex_and_binary_files() {
        let text = file_with(format!("{HEX}\n").as_bytes());
        assert_eq!(SigningKey::load(text.path()).unwrap().secret(), &counting());
        let binary = file_with(&counting());
        assert_eq!(
            SigningKey::load(binary.path()).unwrap().secret(),
            &counting()
        );
    }

    #[test]
    fn load_errors_name_the_path_and_reason() {
        let short = file_with(b"abcd\n");
        let err = SigningKey::load(short.path()).unwrap_err().reason;
        assert!(err.contains(&short.path().display().to_string()), "{err}");
        assert!(err.ends_with("got 4 characters"), "{err}");

        // 32 hex digits in a 32-byte file are a half-length hex key, not binary.
        let half = file_with(&HEX.as_bytes()[..32]);
        let err = SigningKey::load(half.path()).unwrap_err().reason;
        assert!(err.ends_with("got 32 characters"), "{err}");

        let big = file_with(&[b'0'; 5000]);
        let err = SigningKey::load(big.path()).unwrap_err().reason;
        assert!(err.contains("larger than 4096 bytes"), "{err}");

        let binary = file_with(&[0xff; 31]);
        let err = SigningKey::load(binary.path()).unwrap_err().reason;
        assert!(err.contains("31 bytes, not text"), "{err}");

        let missing = Path::new("/nonexistent/wellclear/key.hex");
        let err = SigningKey::load(missing).unwrap_err().reason;
        assert!(
            err.starts_with("signing key /nonexistent/wellclear/key.hex: "),
            "{err}"
        );
    }
}
