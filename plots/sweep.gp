# The metrics of a sweep, one panel each: max_deflection_mm,
# settled_deflection_mm and stroke_mm (reads dir/sweep.csv, writes out).
# Points whose status is not "ok" are left out and counted in the title.
# smc sweep sets (src/cli/sweep.c):
#   layout   "curves": the metrics against one axis, one curve per combination
#                      of the other axes (ngroups of them, titles G[1..ngroups]);
#            "map": two axes as a heat map, a cell per point;
#            "scatter": each metric against each plotted axis, points only
#   xcols    the column of each plotted axis, in order (words)
#   texts    1 for an axis of text values (enum or on/off): plotted at its
#            value index, the values as tick labels; 0 for a number
#   strides, counts   the value index of a point on axis a is
#            (point / stride) % count; curve g runs from point start(g) in
#            steps of the stride
set datafile separator ","
set datafile columnheaders
f = dir."/sweep.csv"
if (!exists("layout")) layout = "curves"
if (!exists("texts")) texts = "0"
if (!exists("strides")) strides = "1"
if (!exists("counts")) counts = "1000000"
if (!exists("ngroups")) ngroups = 1
if (!exists("G")) { array G[ngroups]; do for [g=1:ngroups] { G[g] = "" } }
metrics = "max_deflection_mm settled_deflection_mm stroke_mm"
nx = layout eq "scatter" ? words(xcols) : 1
tall = layout eq "scatter"
W = tall ? 330 * nx + 120 : 1350
keyrows = ngroups > 1 ? (ngroups + 1) / 2 : 0  # the key of the curves: two columns below the panels
H = tall ? 900 : 480 + 20 * keyrows
# margins in pixels: left, right, bottom (room for the key of the curves), top
pad(l, r, b, t) = sprintf("margins %g, %g, %g, %g", l * 1.0 / W, 1 - r * 1.0 / W, b * 1.0 / H, 1 - t * 1.0 / H)
set terminal pngcairo noenhanced size W, H font ",10"
set output out

stats f using (strcol("status") eq "ok" ? 0 : 1) nooutput
npoints = STATS_records
nok = npoints - STATS_sum
head = sprintf("sweep.csv: %d points", npoints).(STATS_sum > 0 ? sprintf(", %d not ok (not drawn)", STATS_sum) : "")

col(a) = word(xcols, a)
text(a) = word(texts, a) eq "1"
count(a) = int(word(counts, a))
idx(a) = (int(column("point")) / int(word(strides, a))) % count(a)
ok(m) = strcol("status") eq "ok" ? column(m) : NaN
# curve g: xn points from start(g) in steps of xs (a scatter panel: all points)
curves = layout eq "curves"
xs = curves ? int(word(strides, 1)) : 1
xn = curves ? count(1) : npoints
start(g) = (g / xs) * xn * xs + g % xs
# about ten tick labels per axis of text values
lab(a) = idx(a) % ceil(count(a) / 10.0) == 0 ? strcol(col(a)) : ""
# using-spec of axis a: the value index and its label for text, else the value
# (sorted along a curve)
sorted = curves ? " smooth unique" : ""
xuse(a) = text(a) ? sprintf("(idx(%d)):(ok(m)):xtic(lab(%d))", a, a) : sprintf("(column('%s')):(ok(m))%s", col(a), sorted)
style = layout eq "scatter" ? "points pt 7 ps 0.6" : "linespoints lw 2 pt 7 ps 0.8"
# rng: the value range of metric m (eval limits), at least minspan wide so
# that solver noise on a constant metric (1e-5 mm) does not fill a panel
minspan = 0.01
min(a, b) = a < b ? a : b
max(a, b) = a > b ? a : b
limits = "set autoscale; stats f using (ok(m)) nooutput; "\
         ."lo = min(STATS_min, 0.5 * (STATS_min + STATS_max - minspan)); "\
         ."hi = max(STATS_max, 0.5 * (STATS_min + STATS_max + minspan)); "\
         ."rng = sprintf('[%.9g:%.9g]', lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo))"
set grid
set ylabel "mm"
set format y "%.6g"
set format cb "%.6g"

draw = nok > 0 ? layout : "nothing"
if (draw eq "nothing") {
    unset border
    unset tics
    unset ylabel
    set label "no point is ok: see the status and error columns of sweep.csv" at graph 0.5, 0.5 center
    set title head
    plot [0:1] [0:1] NaN notitle
}
if (draw eq "map") {
    eval "set multiplot layout 1, 3 title head ".pad(80, 90, 60, 60).sprintf(" spacing %g", 170.0 / W)
    set xlabel col(1)
    set ylabel col(2)
    unset grid
    do for [m in metrics] {
        set title m
        eval limits
        eval "set cbrange ".rng
        plot f using (idx(1)):(idx(2)):(ok(m)):xtic(lab(1)):ytic(lab(2)) with image notitle
    }
    unset multiplot
}
if (draw eq "curves" || draw eq "scatter") {
    eval sprintf("set multiplot layout %d, %d title head ", tall ? 3 : 1, tall ? nx : 3).pad(80, 30, 60 + 20 * keyrows, 60).sprintf(" spacing %g, %g", 90.0 / W, 90.0 / H)
    set offsets graph 0.08, graph 0.08, 0, 0
    set key at screen 0.5, 0.01 center bottom vertical maxrows (keyrows > 0 ? keyrows : 1) box
    do for [m in metrics] {
        eval limits
        set autoscale xfix
        eval "set yrange ".rng
        do for [a=1:nx] {
            set title m
            set xlabel col(a)
            if (text(a) && count(a) > 4) { set xtics rotate by -30 } else { set xtics norotate }
            if (m ne word(metrics, 1) || a > 1 || ngroups == 1) { unset key }
            eval sprintf("plot for [g=0:ngroups-1] f every xs::start(g)::start(g) + (xn - 1) * xs using %s with %s title G[g+1]", xuse(a), style)
            set xtics autofreq
        }
    }
    unset multiplot
}
