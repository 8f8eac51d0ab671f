//! The `ficl` binary users run carries no fault injector: the reliability tests' kills, power
//! losses, full disks and NaNs live in `ficl-faulty` (crates/faults), whose hooks `ficl` never
//! installs. Checked on the bytes of the binary these tests run, which cargo built in the same
//! invocation as `ficl-faulty` (so a feature shared between the two would show here).

/// Strings only the injector holds (its variable, its trace prefix, its plan's syntax);
/// `crates/faults/tests/reliability.rs` checks that `ficl-faulty` holds them.
const INJECTOR_STRINGS: [&str; 3] = ["FICL_FAULT", "ficl-fault: ", "enospc@NAME#K"];

#[test]
fn the_ficl_binary_holds_no_fault_injector() {
    let bytes = std::fs::read(env!("CARGO_BIN_EXE_ficl")).unwrap();
    for needle in INJECTOR_STRINGS {
        assert!(
            !bytes.windows(needle.len()).any(|w| w == needle.as_bytes()),
            "the ficl binary contains {needle:?}"
        );
    }
}
