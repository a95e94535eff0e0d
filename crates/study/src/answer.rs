//! Why a participant's answers are refused: the field at fault and what is
//! wrong (a questionnaire's item, a comprehension check's question). The
//! server answers it 422 `invalid_answer` with the field.

/// Why answers are refused: the field and what is wrong.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("`{field}`: {message}")]
pub struct AnswerError {
    /// The field (column) at fault.
    pub field: String,
    /// What is wrong.
    pub message: String,
}
