//! The view's control token: the secret a page must show to command a vehicle when
//! `--web-control` serves the view beyond loopback, where any machine that reaches the port
//! could otherwise open the page and have its orders signed.
//!
//! Depends on nothing of svquad's; compared in constant time (`subtle`), drawn from the
//! operating system's randomness (`rand`).

use rand::Rng as _;
use subtle::ConstantTimeEq as _;

/// Bytes of randomness in a generated token (printed as twice as many hexadecimal digits).
const GENERATED_BYTES: usize = 16;
/// The shortest token `--web-token` accepts: a guessable secret is none.
pub const MIN_LEN: usize = 16;
/// The query parameter of `/ws` that carries the token (the page passes on its own).
pub const QUERY_KEY: &str = "token";

/// Why a `--web-token` is refused.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum TokenError {
    /// Too short to be a secret.
    #[error("--web-token: {0} characters; a token has at least {MIN_LEN}")]
    TooShort(usize),
    /// A character that a URL would have to escape.
    #[error(
        "--web-token: '{0}' is not allowed; a token is letters, digits, '-' and '_' (it goes in \
         the page's address as it is)"
    )]
    BadChar(char),
}

/// A secret that lets a page command the vehicle.
#[derive(Clone, PartialEq, Eq)]
pub struct ControlToken(String);

impl std::fmt::Debug for ControlToken {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ControlToken(..)")
    }
}

impl ControlToken {
    /// A fresh random token.
    pub fn generate() -> ControlToken {
        let mut bytes = [0u8; GENERATED_BYTES];
        rand::rng().fill_bytes(&mut bytes);
        ControlToken(bytes.iter().map(|b| format!("{b:02x}")).collect())
    }

    /// The token given with `--web-token`, checked.
    pub fn parse(text: &str) -> Result<ControlToken, TokenError> {
        if let Some(c) = text
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || *c == '-' || *c == '_'))
        {
            return Err(TokenError::BadChar(c));
        }
        if text.len() < MIN_LEN {
            return Err(TokenError::TooShort(text.len()));
        }
        Ok(ControlToken(text.to_string()))
    }

    /// The token as it goes in the page's address.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// True when `shown` is this token; the time taken does not depend on where they differ.
    pub fn matches(&self, shown: &str) -> bool {
        bool::from(self.0.as_bytes().ct_eq(shown.as_bytes()))
    }

    /// True when the request to `/ws` shows this token: in its query (`?token=…`, as the page
    /// sends it) or as `Authorization: Bearer …` (for a script).
    pub fn shown_by(&self, query: Option<&str>, authorization: Option<&str>) -> bool {
        let in_query = query.into_iter().flat_map(|q| q.split('&')).any(|pair| {
            pair.split_once('=')
                .is_some_and(|(k, v)| k == QUERY_KEY && self.matches(v))
        });
        let in_header = authorization
            .and_then(|h| h.strip_prefix("Bearer "))
            .is_some_and(|v| self.matches(v.trim()));
        in_query | in_header
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_generated_token_is_long_random_and_matches_only_itself() {
        let a = ControlToken::generate();
        let b = ControlToken::generate();
        assert_eq!(a.as_str().len(), 2 * GENERATED_BYTES);
        assert_ne!(a, b);
        assert!(a.matches(a.as_str()));
        assert!(!a.matches(b.as_str()));
        assert!(!a.matches(&a.as_str()[1..]));
        assert!(!a.matches(""));
        assert_eq!(ControlToken::parse(a.as_str()), Ok(a));
    }

    #[test]
    fn the_token_is_read_from_the_query_or_a_bearer_header() {
        let t = ControlToken::parse("abcdefghijklmnop").unwrap();
        assert!(t.shown_by(Some("token=abcdefghijklmnop"), None));
        assert!(t.shown_by(Some("x=1&token=abcdefghijklmnop"), None));
        assert!(t.shown_by(None, Some("Bearer abcdefghijklmnop")));
        assert!(!t.shown_by(Some("token=abcdefghijklmnoq"), None));
        assert!(!t.shown_by(Some("tok=abcdefghijklmnop"), None));
        assert!(!t.shown_by(None, Some("Basic abcdefghijklmnop")));
        assert!(!t.shown_by(None, None));
    }

    #[test]
    fn a_short_or_unsafe_given_token_is_refused_saying_why() {
        assert_eq!(ControlToken::parse("short"), Err(TokenError::TooShort(5)));
        assert_eq!(
            ControlToken::parse("abcdefghijklmnop&x"),
            Err(TokenError::BadChar('&'))
        );
    }
}
