/* SPDX-License-Identifier: MIT
 * fuzz_main.c — libFuzzer's entry point for one target of targets.c, chosen at compile
 * time with -DFUZZ_TARGET=fuzz_<name> (`make fuzz` builds build/fuzz/fuzz_<name> from
 * this file once per target). libFuzzer supplies main(). */
#include "targets.h"

#ifndef FUZZ_TARGET
#error "compile with -DFUZZ_TARGET=fuzz_<name> (see tests/fuzz/targets.h)"
#endif

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    return FUZZ_TARGET(data, size);
}
