#!/usr/bin/env bash
# Regenerates every picture in docs/images/ from the release binary, headless: the paper's
# snapshot figures through `clump render` presets, the exponent plots through `clump paper` at
# the quick scale, and the explorer's own screenshot under Xvfb (a whole 1280 × 800 window,
# reduced to 256 colours by ffmpeg where it is installed, to stay under 300 kB). About a minute
# on 2 cores.
#
#   docs/images/regenerate.sh            (builds target/release/clump if it is missing)
#   CLUMP=path/to/clump docs/images/regenerate.sh
#
# Needs a graphics adapter (a software one is enough: mesa-vulkan-drivers) and, for the
# explorer's screenshot, xvfb-run (xvfb xauth libx11-xcb1 libxcursor1 libxi6 libxrandr2
# libxkbcommon-x11-0); without xvfb-run the screenshot is left as it is.
set -euo pipefail
cd "$(dirname "$0")/../.."
clump=${CLUMP:-target/release/clump}
[ -x "$clump" ] || cargo build --release --locked
images=docs/images
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "${XDG_RUNTIME_DIR:=$work/xdg}" && chmod 0700 "$XDG_RUNTIME_DIR"
export XDG_RUNTIME_DIR
size=(--width 600 --height 600 --quiet)
# Pictures full of particles compress poorly: these two are smaller, to stay near 300 kB.
small=(--width 400 --height 400 --quiet)

# The paper's snapshot figures (Figs. 1, 6 and 10) and a clustering granular gas.
"$clump" render --preset fig1 "${size[@]}" --out "$work/fig1"
cp "$work/fig1/t0000100.png" "$images/fig1-t100.png"
cp "$work/fig1/t0001000.png" "$images/fig1-t1000.png"
"$clump" render --preset fig6 "${size[@]}" --out "$images/fig6.png"
"$clump" render --preset fig10 "${small[@]}" --out "$images/fig10.png"
"$clump" render --model ggm --dim 2 --phi 0.3 --n 16000 --e 0.6 --at 200 "${small[@]}" \
    --out "$images/clustering.png"

# Table I against the paper, θ_i against E (Fig. 3), E(t) and m(t) with power laws (Fig. 7).
for target in table1 fig3 fig7; do
    "$clump" paper "$target" --scale quick --out "$work/paper" --quiet >/dev/null
done
cp "$work/paper/table1/exponents.png" "$images/table1.png"
cp "$work/paper/fig3/theta_i.png" "$images/theta_i.png"
cp "$work/paper/fig7/energy.png" "$images/energy.png"
cp "$work/paper/fig7/mass.png" "$images/mass.png"

# The explorer, by its own screenshot.
if command -v xvfb-run >/dev/null 2>&1; then
    xvfb-run -a -s "-screen 0 1280x800x24" "$clump" explore --preset clustering \
        --window 1280x800 --frames 150 --screenshot "$work/explorer.png" >/dev/null
    if command -v ffmpeg >/dev/null 2>&1; then
        # The panels are a few flat colours and the scene one colour map: 256 colours without
        # dithering look the same at a quarter of the bytes.
        ffmpeg -loglevel error -y -i "$work/explorer.png" -vf \
            "split[a][b];[a]palettegen=max_colors=256:stats_mode=full[p];[b][p]paletteuse=dither=none" \
            -pix_fmt pal8 "$images/explorer.png"
    else
        cp "$work/explorer.png" "$images/explorer.png"
    fi
else
    echo "xvfb-run is not installed: $images/explorer.png left as it is" >&2
fi
ls -l "$images"/*.png
