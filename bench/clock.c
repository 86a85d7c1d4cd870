/* The core clock, estimated: a chain of dependent 64-bit adds retires one add a cycle, so
 * ten of them per loop iteration, timed over 3·10^9 adds, give the cycles per second (x86-64
 * only; the loop's own counter runs beside the chain). bench/scaling.sh builds and runs it. */
#include <stdio.h>
#include <time.h>

#define ADD "add $1, %0\n\t"

int main(void) {
  unsigned long x = 1, n = 300000000UL;
  struct timespec a, b;
  clock_gettime(CLOCK_MONOTONIC, &a);
  for (unsigned long i = 0; i < n; i++)
    __asm__ volatile(ADD ADD ADD ADD ADD ADD ADD ADD ADD ADD : "+r"(x));
  clock_gettime(CLOCK_MONOTONIC, &b);
  double s = (b.tv_sec - a.tv_sec) + (b.tv_nsec - a.tv_nsec) / 1e9;
  printf("%.2f GHz (x=%lu)\n", 10.0 * n / s / 1e9, x);
  return 0;
}
