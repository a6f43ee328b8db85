//! A shipped scene with up to eight edits to its JSON and buffer, as .gltf or .glb
//! (kiln_fuzz::mutation); see README.md, Fuzzing. With KILN_FUZZ_WRITE=<file> set, each input's
//! scene file is also written there, to turn an artifact into a regression file.
#![no_main]

libfuzzer_sys::fuzz_target!(|mutation: kiln_fuzz::mutation::Mutation| {
    let file = mutation.file();
    if let Some(out) = std::env::var_os("KILN_FUZZ_WRITE") {
        std::fs::write(out, &file).expect("write KILN_FUZZ_WRITE");
    }
    kiln_fuzz::exercise(&file)
});
