// Mesa's llvmpipe (22.3, Debian 12) leaks 112 bytes per GL context on its first draw call,
// allocated from JIT code that LeakSanitizer cannot name, so no suppression can match it:
// a 40-line program of plain GL calls with no mxr code shows the same. Leak checking is
// off for this binary only; ASan's address checks and UBSan stay on, and test_interact
// keeps leak checking.
extern "C" const char* __asan_default_options() { return "detect_leaks=0"; }
