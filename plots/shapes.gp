# Beam shapes y(x) at the sampled times of the first and the last cycle (and of
# cycle, if set; at most 3 per cycle in a run of several: see
# shape_blocks.gpi); reads dir/shapes.csv, writes out.
set terminal pngcairo noenhanced size 900,520 font ",11"
set output out
set datafile separator ","
set key outside below center horizontal maxcols 3
set xlabel "x_mm"
set ylabel "y_mm"
set size ratio -1
set grid
f = dir."/shapes.csv"
here = "./"
do for [i=1:strlen(ARG0)] { if (ARG0[i:i] eq "/") { here = ARG0[1:i] } }
load here."shape_blocks.gpi"
plot for [b in sel] f index (b + 0) using 3:4 with lines lw 2 dt dash(b + 1) lc colour(b + 1) title title_of(b + 1)
if (drawn_log ne "") { set print drawn_log append; do for [b in sel] { print "shapes.gp: curve ".title_of(b + 1) }; unset print }
