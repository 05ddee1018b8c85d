//! One error type for the whole crate. The variant decides the process exit code:
//! bad input (scene file, CLI value, output path) exits 1, a missing Vulkan loader or
//! device exits 2, so scripts can tell "fix your scene" from "install a driver".

use std::fmt;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad user input: scene file, CLI value or output path. The message names the
    /// file, the object and what is wrong.
    #[error("{0}")]
    Input(String),
    /// No Vulkan loader or no usable device; the message says what to install.
    #[error("{0}")]
    NoDevice(String),
    /// A Vulkan call failed at run time (out of memory, device lost, ...).
    #[error("{0}")]
    Gpu(String),
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// `file: object 'name': message`, the shape of every scene error.
    pub fn object(file: &str, object: &str, message: impl fmt::Display) -> Self {
        Error::Input(format!("{file}: object '{object}': {message}"))
    }

    /// `file: message`, for errors that belong to no single object.
    pub fn file(file: &str, message: impl fmt::Display) -> Self {
        Error::Input(format!("{file}: {message}"))
    }

    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input(_) => 1,
            Error::NoDevice(_) => 2,
            Error::Gpu(_) => 3,
        }
    }
}

/// Wraps a Vulkan result with the call that produced it.
pub(crate) trait VkContext<T> {
    fn vk(self, what: &str) -> Result<T>;
}

impl<T> VkContext<T> for std::result::Result<T, ash::vk::Result> {
    fn vk(self, what: &str) -> Result<T> {
        self.map_err(|e| Error::Gpu(format!("{what} failed: {e}")))
    }
}
