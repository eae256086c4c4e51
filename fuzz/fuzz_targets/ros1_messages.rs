#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| cdsp_corpus::targets::ros1_messages(data));
