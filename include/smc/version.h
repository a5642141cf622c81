/* User tier (through smc/common.h): the library's version, the one place it is written (the Makefile reads
 * SMC_VERSION from here).  smc_version() (smc/common.h) returns the version
 * the library was built as, which a program can compare with the macros it
 * was compiled against. */
#ifndef SMC_VERSION_H
#define SMC_VERSION_H

#define SMC_VERSION_MAJOR 0
#define SMC_VERSION_MINOR 1
#define SMC_VERSION_PATCH 0
#define SMC_VERSION "0.1.0"

#endif
