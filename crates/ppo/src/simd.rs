//! Runtime selection of AVX-512 or AVX2 builds of the hand-written kernels: the shared
//! [`berteam_kernels::dispatch!`].

pub(crate) use berteam_kernels::dispatch;
