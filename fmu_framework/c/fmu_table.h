/* One row of a native FMU's generated variable table (fmu_variables.c): what the FMI layer
 * checks a value against. Generated from the FMU's variables.py by the build. */
#ifndef SNAKE_FMU_TABLE_H
#define SNAKE_FMU_TABLE_H

enum { T_REAL, T_INTEGER, T_BOOLEAN };
enum { C_PARAMETER, C_CALCULATED, C_INPUT, C_OUTPUT, C_LOCAL };
enum { V_FIXED, V_TUNABLE, V_DISCRETE, V_CONTINUOUS };
enum { F_MIN = 1, F_MIN_EXCLUSIVE = 2, F_MAX = 4 };

typedef struct {
    const char *name;          /* FMI name, e.g. "m[1]" */
    unsigned char type, causality, variability, flags;
    double start, min, max;
    const char *min_text, *max_text;   /* the bounds as the variable table writes them */
} fmu_variable;

#endif
