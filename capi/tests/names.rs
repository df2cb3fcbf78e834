//! The C names of the step statuses: the code the C API reports for each runtime status names
//! it as traces and summaries do, and a code out of range is "unknown".

use mca_capi::mca_status_name;
use mca_capi::types::McaStepStatus;
use mca_runtime::StepStatus;
use std::ffi::CStr;

fn name(code: u32) -> &'static str {
    // SAFETY: mca_status_name returns a static NUL-terminated string for every code.
    unsafe { CStr::from_ptr(mca_status_name(code)) }
        .to_str()
        .expect("an ASCII name")
}

#[test]
fn each_status_code_is_named_as_the_runtime_names_it() {
    for status in [
        StepStatus::Solved,
        StepStatus::SolvedInaccurate,
        StepStatus::Relaxed,
        StepStatus::Suboptimal,
        StepStatus::IterationCap,
        StepStatus::Infeasible,
        StepStatus::NumericalTrouble,
    ] {
        let code = McaStepStatus::from(status) as u32;
        assert_eq!(name(code), status.as_str(), "code {code}");
    }
    assert_eq!(name(7), "unknown");
    assert_eq!(name(u32::MAX), "unknown");
}
