// Function multiversioning: BAILANDO_TARGET_CLONES("avx", "default") before a function builds a
// clone per target and an ifunc that picks one when the program is loaded (GCC / clang
// target_clones, x86-64 only). Every use computes the same IEEE results in each clone (the
// comment at the use says why), so the choice changes speed only.
//
// Off under ThreadSanitizer: the ifunc resolver runs while the dynamic loader relocates the
// program, before TSan's runtime is set up, and TSan's instrumentation of it crashes the process
// at start-up (scripts/sanitize.sh thread). The default clone is then used everywhere.
#pragma once

#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define BAILANDO_THREAD_SANITIZER 1
#endif
#endif
#if defined(__SANITIZE_THREAD__)
#define BAILANDO_THREAD_SANITIZER 1
#endif

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__)) && \
    !defined(BAILANDO_THREAD_SANITIZER)
#define BAILANDO_TARGET_CLONES(...) __attribute__((target_clones(__VA_ARGS__)))
#else
#define BAILANDO_TARGET_CLONES(...)
#endif
