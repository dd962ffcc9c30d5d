/* lib/model/contour.h: which contour entry substitutes for each jaw landmark. The layout is
 * model.h's (right side's n_right entries for landmarks 0-7, then the left side's for 9-16),
 * written out by hand here for ICT's 8 + 8 and for short sides. */
#include "check.h"
#include "model/contour.h"

static void full_sides(void)
{
    for (int i = 0; i < 8; i++)
        CHECK(ml_contour_substitute(i, 8, 8) == i);
    CHECK(ml_contour_substitute(8, 8, 8) == -1); /* the chin */
    CHECK(ml_contour_substitute(9, 8, 8) == 8);
    CHECK(ml_contour_substitute(16, 8, 8) == 15);
    CHECK(ml_contour_substitute(17, 8, 8) == -1); /* a brow */
    CHECK(ml_contour_substitute(-1, 8, 8) == -1);
    CHECK(ml_contour_substitute(67, 8, 8) == -1);
}

static void short_sides(void)
{
    /* 3 on the right, 2 on the left: entries 0-2 right, 3-4 left. */
    CHECK(ml_contour_substitute(2, 3, 2) == 2);
    CHECK(ml_contour_substitute(3, 3, 2) == -1);
    CHECK(ml_contour_substitute(9, 3, 2) == 3);
    CHECK(ml_contour_substitute(10, 3, 2) == 4);
    CHECK(ml_contour_substitute(11, 3, 2) == -1);
    CHECK(ml_contour_substitute(0, 0, 0) == -1 && ml_contour_substitute(9, 0, 0) == -1);
}

int main(void)
{
    RUN(full_sides);
    RUN(short_sides);
    CHECK_EXIT();
}
