//! Many runs: [`compare`] runs every method × seed of a compare config (and a sweep's variants
//! and confirmation round), cell by cell, resumable, under a machine-hour cap, then builds the
//! report; [`slurm`] does the same as a Slurm job array; [`recost`] turns a cost-blind run into
//! the same run under another cost regime without training it again.

pub mod compare;
pub mod recost;
pub mod slurm;
