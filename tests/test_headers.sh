#!/bin/sh
# test_headers: every public header compiles alone as C99 (-pedantic) and as C++11, with
# warnings as errors; each declares its functions inside extern "C"; gaitsim.h includes
# every one of them; no public header includes an x86-only header; and a C++ program
# using gaitsim.h links against libgaitsim.so. Run from the repository root (make test
# sets GAITSIM_BUILD).
BUILD=${GAITSIM_BUILD:-build}
tmp=$(mktemp -d /tmp/gaitsim-headers.XXXXXX) || exit 1
trap 'rm -rf "$tmp"' EXIT
flags="-Iinclude -I$BUILD/gen $(pkg-config --cflags lcm)"
bad_c=""; bad_cxx=""; no_guard=""; missing=""
for h in include/gaitsim.h include/gaitsim/*.h; do
    name=${h#include/}
    printf '#include "%s"\n' "$name" > "$tmp/t.c"
    cp "$tmp/t.c" "$tmp/t.cc"
    cc -std=c99 -pedantic -Wall -Wextra -Werror -fsyntax-only $flags "$tmp/t.c" 2> "$tmp/c.log" || bad_c="$bad_c $name"
    c++ -std=c++11 -pedantic -Wall -Wextra -Werror -fsyntax-only $flags "$tmp/t.cc" 2> "$tmp/cxx.log" || bad_cxx="$bad_cxx $name"
    [ "$h" = include/gaitsim.h ] && continue
    grep -q 'extern "C" {' "$h" || no_guard="$no_guard $name"
    grep -q "^#include \"$name\"" include/gaitsim.h || missing="$missing $name"
done
[ -z "$bad_c" ] && echo "PASS headers_compile_as_c99" || echo "FAIL headers_compile_as_c99:$bad_c"
[ -z "$bad_cxx" ] && echo "PASS headers_compile_as_cxx11" || echo "FAIL headers_compile_as_cxx11:$bad_cxx"
[ -z "$no_guard" ] && echo "PASS headers_extern_c" || echo "FAIL headers_extern_c: no extern \"C\" in$no_guard"
[ -z "$missing" ] && echo "PASS umbrella_includes_all" || echo "FAIL umbrella_includes_all: gaitsim.h lacks$missing"
x86=$(grep -l 'immintrin\|xmmintrin\|emmintrin\|nn_simd\.h' include/gaitsim.h include/gaitsim/*.h)
[ -z "$x86" ] && echo "PASS headers_portable" || echo "FAIL headers_portable: x86-only includes in $x86"

if [ ! -e "$BUILD/libgaitsim.so" ]; then echo "SKIP cxx_links: no $BUILD/libgaitsim.so"; exit 0; fi
cat > "$tmp/p.cc" <<'CXX'
#include "gaitsim.h"
#include <cstdio>
int main()
{
    gs_rng r;
    gs_rng_seed(&r, 1, 2);
    gs_msk_options o;
    gs_msk_options_default(&o);
    std::printf("%s %g %g\n", gs_data_dir(), gs_rng_uniform(&r), o.pd_kp);
    return 0;
}
CXX
if c++ -std=c++11 $flags "$tmp/p.cc" -o "$tmp/p" -L"$BUILD" -lgaitsim -Wl,-rpath,"$PWD/$BUILD" 2> "$tmp/link.log" &&
   "$tmp/p" > /dev/null; then
    echo "PASS cxx_links"
else
    echo "FAIL cxx_links: $(head -3 "$tmp/link.log")"
fi
