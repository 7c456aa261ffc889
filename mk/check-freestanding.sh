#!/usr/bin/env bash
# Checks the firmware core is freestanding C: firmware/src and firmware/include include only <stdint.h>,
# <stdbool.h>, <stddef.h>, <math.h> and the project's own headers, and the library ($1) calls nothing
# outside itself but libm's exact functions (plus memcpy/memset/memmove, which compilers emit for struct copies).
# Exact: IEEE 754 gives sqrt, fma, fmod, the roundings and the like one correct result on every CPU and libm; a
# sine or cosine differs between glibc and newlib in the last bits, so the firmware's come from fmath.c (rc_*),
# and the host programs and the Cortex-M image compute the same bits.
set -euo pipefail
lib=${1:?usage: check-freestanding.sh LIB.a}
bad=0
while IFS= read -r line; do
  file=${line%%:*}; rest=${line#*:}; rest=${rest#*:}
  inc=$(sed -E 's/^[[:space:]]*#[[:space:]]*include[[:space:]]*//' <<<"$rest")
  case "$inc" in
    '<stdint.h>'*|'<stdbool.h>'*|'<stddef.h>'*|'<math.h>'*) ;;
    '"robot_params.h"'*) ;;
    '"'*)
      name=${inc#\"}; name=${name%%\"*}
      if [ ! -f "firmware/include/$name" ] && [ ! -f "$(dirname "$file")/$name" ]; then
        echo "check-freestanding: $file: $inc is not a project header"; bad=1
      fi ;;
    *) echo "check-freestanding: $file: $inc is not allowed (only stdint, stdbool, stddef, math)"; bad=1 ;;
  esac
done < <(grep -rnE '^[[:space:]]*#[[:space:]]*include' firmware/src firmware/include --include='*.c' --include='*.h')

defined=$(nm -g --defined-only "$lib" 2>/dev/null | awk 'NF==3{print $3}' | sort -u)
undef=$(nm -u "$lib" 2>/dev/null | awk '{print $NF}' | grep -v ':$' | sort -u)
libm='^(memcpy|memset|memmove|(sqrt|fabs|floor|ceil|round|lround|trunc|fmod|remainder|copysign|fmin|fmax|fma|ldexp|frexp|modf|nearbyint|rint|lrint)f?)$'
for s in $(comm -23 <(echo "$undef") <(echo "$defined")); do
  if [[ $s == rc_* ]]; then
    echo "check-freestanding: warning: $s is not in the library yet (a module still to land)"
  elif ! grep -qE "$libm" <<<"$s"; then
    echo "check-freestanding: $lib needs '$s', which is neither in the library nor an exact libm function (fmath.h has the rest)"; bad=1
  fi
done
[ $bad -eq 0 ] && echo "check-freestanding: ok ($(grep -rlE '#[[:space:]]*include' firmware/src firmware/include | wc -l) files, library imports: $(comm -23 <(echo "$undef") <(echo "$defined") | tr '\n' ' '))"
exit $bad
