# Cross-section temperature at the shape times of the first and the last cycle
# (and of cycle, if set; see shape_blocks.gpi), one panel each, on one colour
# scale: the minimum to the maximum of the whole file.  Two panels a row, or
# with place_of (a run of several cycles) a row per cycle, a column per place
# (heating starts, end of heating, end of cooling).  Reads
# dir/thermal_map.csv (the SMP cells: time_s, y_mm, z_mm, temperature_C),
# writes out.  smc run sets the cell grid: ny x nz cells over width_mm x
# thickness_mm; each cell is filled as a rectangle (a cell a wire covers is
# not in the file and stays blank).
set datafile separator ","
f = dir."/thermal_map.csv"
here = "./"
do for [i=1:strlen(ARG0)] { if (ARG0[i:i] eq "/") { here = ARG0[1:i] } }
load here."shape_blocks.gpi"
# the panels' positions along the rows (Pos[b + 1] for set b), ncol a row
ncol = places ? 3 : 2
array Pos[n]
at = 0
do for [b in sel] {
    if (panel_col(b + 1) >= 0) { at = at + (panel_col(b + 1) - at % ncol + ncol) % ncol }
    Pos[b + 1] = at
    at = at + 1
}
rows = (at + ncol - 1) / ncol
set terminal pngcairo noenhanced size 1000, 60 + 200 * rows font ",10"
set output out
stats f using 4 nooutput
set cbrange [STATS_min : STATS_max > STATS_min ? STATS_max : STATS_min + 1]
dy = 1.0 * width_mm / ny
dz = 1.0 * thickness_mm / nz
# the cell of a point: z_mm is the cell's area centroid, off its centre next to a wire
zc(z) = -0.5 * thickness_mm + (floor((z + 0.5 * thickness_mm) / dz) + 0.5) * dz
set xrange [-0.5 * width_mm : 0.5 * width_mm]
set yrange [-0.5 * thickness_mm : 0.5 * thickness_mm]
set palette defined (0 "navy", 1 "blue", 2 "cyan", 3 "yellow", 4 "red", 5 "dark-red")
set cblabel "temperature_C (one scale for all panels)"
set colorbox user origin screen 0.9, screen 0.1 size screen 0.02, screen 0.8
set xlabel "y_mm (across the width)"
set ylabel "z_mm"
set style fill solid 1.0 noborder
set multiplot layout rows, ncol margins 0.07, 0.82, 60.0 / (60 + 200 * rows), 1 - 40.0 / (60 + 200 * rows) spacing 0.08, 90.0 / (60 + 200 * rows)
at = 0
do for [b in sel] {
    while (at < Pos[b + 1]) { set multiplot next; at = at + 1 }
    set title title_of(b + 1)
    plot f index (b + 0) using 2:(zc($3)):(0.51 * dy):(0.51 * dz):4 with boxxyerror lc palette notitle
    at = at + 1
}
unset multiplot
if (drawn_log ne "") { set print drawn_log append; do for [b in sel] { print "thermal_map.gp: panel ".title_of(b + 1) }; unset print }
