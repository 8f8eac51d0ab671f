//! `ficl-faulty`: the `ficl` command line with the faults `FICL_FAULT` names injected (see the
//! crate doc). Only the reliability tests run it.

fn main() {
    ficl_faults::install_from_env();
    ficl::main();
}
