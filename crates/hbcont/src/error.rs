//! The one error of the application layer: what failed, by kind, with the whole message (every
//! context it was given, then the library's own message and its causes, joined by `: `).

/// What failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Bad input: an option, a model field (the pointer in [`Error::pointer`]), or a request the
    /// job cannot serve; nothing was computed.
    Input,
    /// The numerics failed (Newton, the continuation, a time-domain run); the message has the
    /// numbers.
    Numerics,
    /// A file or a folder could not be read or written.
    Io,
}

/// An error of the application layer.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{message}")]
pub struct Error {
    kind: Kind,
    pointer: Option<String>,
    message: String,
}

/// The application layer's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An error of `kind` with `message`.
    pub fn new(kind: Kind, message: impl Into<String>) -> Self {
        Self {
            kind,
            pointer: None,
            message: message.into(),
        }
    }

    /// Bad input, with what is allowed in `message`.
    pub fn input(message: impl Into<String>) -> Self {
        Self::new(Kind::Input, message)
    }

    /// A numerical failure, with its numbers in `message`.
    pub fn numerics(message: impl Into<String>) -> Self {
        Self::new(Kind::Numerics, message)
    }

    /// What failed.
    pub fn kind(&self) -> Kind {
        self.kind
    }

    /// The JSON pointer (RFC 6901) of the model file's field at fault, for a model-file error.
    pub fn pointer(&self) -> Option<&str> {
        self.pointer.as_deref()
    }

    /// The whole message.
    pub fn message(&self) -> &str {
        &self.message
    }

    /// The error with `context` in front of its message (its kind kept).
    #[must_use]
    pub fn context(mut self, context: impl std::fmt::Display) -> Self {
        self.message = format!("{context}: {}", self.message);
        self
    }

    /// An error of `kind` from a library error, its message followed by its causes'.
    fn chained(kind: Kind, e: &dyn std::error::Error) -> Self {
        let mut message = e.to_string();
        let mut next = e.source();
        while let Some(c) = next {
            message.push_str(": ");
            message.push_str(&c.to_string());
            next = c.source();
        }
        Self::new(kind, message)
    }
}

impl From<hb_core::HbError> for Error {
    fn from(e: hb_core::HbError) -> Self {
        use hb_core::HbError as H;
        let kind = match &e {
            H::NewtonDiverged { .. } | H::SingularJacobian { .. } | H::NonFinite { .. } => {
                Kind::Numerics
            }
            _ => Kind::Input,
        };
        let mut out = Self::chained(kind, &e);
        if let H::ModelFile { pointer, .. } = &e {
            out.pointer = Some(pointer.clone());
        }
        out
    }
}

impl From<cont::ContError> for Error {
    fn from(e: cont::ContError) -> Self {
        match e {
            cont::ContError::Hb(h) => {
                let kind = match &h {
                    hb_core::HbError::InvalidParameter { .. }
                    | hb_core::HbError::ModelFile { .. } => Kind::Input,
                    _ => Kind::Numerics,
                };
                Self {
                    kind,
                    ..Self::from(h)
                }
            }
            e @ cont::ContError::InvalidSetting { .. } => Self::chained(Kind::Input, &e),
            e => Self::chained(Kind::Numerics, &e),
        }
    }
}

impl From<sim::SimError> for Error {
    fn from(e: sim::SimError) -> Self {
        let kind = match e {
            sim::SimError::InvalidParameter { .. } => Kind::Input,
            _ => Kind::Numerics,
        };
        Self::chained(kind, &e)
    }
}

impl From<floquet::FloquetError> for Error {
    fn from(e: floquet::FloquetError) -> Self {
        Self::chained(Kind::Numerics, &e)
    }
}

impl From<std::io::Error> for Error {
    fn from(e: std::io::Error) -> Self {
        Self::chained(Kind::Io, &e)
    }
}

impl From<serde_json::Error> for Error {
    /// Serialising a document fails only on a number that is not finite: a numerical failure.
    fn from(e: serde_json::Error) -> Self {
        Self::chained(Kind::Numerics, &e)
    }
}

/// Context for a result or an option, as `anyhow::Context` gives it: the message in front, the
/// kind kept (an empty option is bad input).
pub trait Context<T> {
    /// With `context` in front of the error's message.
    ///
    /// # Errors
    /// The error, or for `None` an input error, with `context` in front.
    fn context(self, context: impl std::fmt::Display) -> Result<T>;

    /// With the message `f` gives in front of the error's message.
    ///
    /// # Errors
    /// As [`Context::context`].
    fn with_context<C: std::fmt::Display>(self, f: impl FnOnce() -> C) -> Result<T>;
}

impl<T, E: Into<Error>> Context<T> for std::result::Result<T, E> {
    fn context(self, context: impl std::fmt::Display) -> Result<T> {
        self.map_err(|e| e.into().context(context))
    }

    fn with_context<C: std::fmt::Display>(self, f: impl FnOnce() -> C) -> Result<T> {
        self.map_err(|e| e.into().context(f()))
    }
}

impl<T> Context<T> for Option<T> {
    fn context(self, context: impl std::fmt::Display) -> Result<T> {
        self.ok_or_else(|| Error::input(context.to_string()))
    }

    fn with_context<C: std::fmt::Display>(self, f: impl FnOnce() -> C) -> Result<T> {
        self.ok_or_else(|| Error::input(f().to_string()))
    }
}

/// Returns an input error with the formatted message.
macro_rules! bail {
    ($($arg:tt)*) => {
        return Err($crate::error::Error::input(format!($($arg)*)))
    };
}
pub(crate) use bail;

/// An input error with the formatted message.
macro_rules! input {
    ($($arg:tt)*) => {
        $crate::error::Error::input(format!($($arg)*))
    };
}
pub(crate) use input;
