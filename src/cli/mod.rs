//! The command line's parts: the commands and options (`args`), the failure and its exit
//! status (`error`), the offline commands (`offline`) and the live ones (`live`).

pub(crate) mod args;
pub(crate) mod error;
pub(crate) mod live;
pub(crate) mod offline;
