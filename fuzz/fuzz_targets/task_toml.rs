#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| cdsp_corpus::targets::task_toml(data));
