//! Typed errors of the vision pipeline.

/// Why a vision setting or input is refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum VisionError {
    /// A setting out of its domain: the field and why.
    #[error("{field}: {reason}")]
    Invalid {
        /// The field, e.g. `width_px`.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// A sky (or an image) built for another camera size.
    #[error("image is {actual_px:?} px but the camera is {expected_px:?} px")]
    SizeMismatch {
        /// The camera's (width, height), px.
        expected_px: (u32, u32),
        /// The image's (width, height), px.
        actual_px: (u32, u32),
    },
}

/// A [`VisionError::Invalid`].
pub(crate) fn invalid(field: &'static str, reason: impl Into<String>) -> VisionError {
    VisionError::Invalid {
        field,
        reason: reason.into(),
    }
}

/// Refuses a non-finite value or one outside `[min, max]`.
pub(crate) fn check_range(
    field: &'static str,
    value: f64,
    min: f64,
    max: f64,
) -> Result<(), VisionError> {
    if !(value.is_finite() && value >= min && value <= max) {
        return Err(invalid(
            field,
            format!("{value}: must be in [{min}, {max}]"),
        ));
    }
    Ok(())
}
