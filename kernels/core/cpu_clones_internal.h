// Internal: function multi-versioning of the CPU twins' hot loops. VKSLAM_CPU_CLONES compiles a
// function for AVX-512, AVX2 and baseline x86-64 and lets the loader pick the copy the processor
// runs (Debian's compilers target baseline x86-64), and flattens what it calls into it so that
// its loops vectorize. With other processors (ARM, where the baseline already has NEON) or
// compilers it only flattens; in the sanitizer build it does neither (flattening the
// instrumented code makes that build take minutes).
#pragma once

#if defined(__SANITIZE_ADDRESS__)
#define VKSLAM_CPU_CLONES
#elif defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define VKSLAM_CPU_CLONES \
  __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"), flatten))
#elif defined(__GNUC__)
#define VKSLAM_CPU_CLONES __attribute__((flatten))
#else
#define VKSLAM_CPU_CLONES
#endif
