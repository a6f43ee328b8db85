//! Raw bytes as a scene file (.gltf JSON or .glb): seeds are the shipped scenes and the files of
//! tests/data; see README.md, Fuzzing.
#![no_main]

libfuzzer_sys::fuzz_target!(|bytes: &[u8]| kiln_fuzz::exercise(bytes));
