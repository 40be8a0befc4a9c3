"""Branches of periodic orbits followed in omega or in any parameter, and their bifurcations.

Pseudo-arclength continuation of the fixed points of P^k (``vibro.orbits.shooting``) in
y = (x / state scale, p / parameter scale): a predictor along the branch's tangent, then Newton
on [P^k(x) - x; t . (y - y_pred)] = 0, so the branch passes folds. dP^k/dp is a central
difference (one-sided at the end of the parameter's admissible range, which the system file's
own checks set; omega > 0). The step grows when the corrector converges fast and halves when it
fails; near grazing it is at most ``GRAZING_FRACTION`` of the predicted arclength to it (the
map's Jacobian grows like 1 / sqrt(distance) there). Where the corrector fails at the shortest
step, the branch crosses the grazing by Newton at fixed parameters just either side: the branch
on the other side has another number of impacts, and may turn back (a non-smooth fold).

Bifurcations are detected between consecutive points by sign changes of test functions of the
multipliers. A fold, doubling or Neimark-Sacker point is reported only where it is shown: the
sign change lies on one smooth piece of the branch (one number of impacts; across a grazing the
multipliers jump, and the segment is split at the grazing), it is located there by safeguarded
regula falsi (Illinois) on the chord's hyperplanes without leaving the piece, and the multipliers
at the located point are those of the bifurcation (``MU_ATOL``):

- fold: prod(mu - 1) (a real multiplier at +1 where the parameter turns back; else a branch point);
- period doubling: prod(mu + 1) (a real one at -1). There the period-2k branch crosses the
  period-k one as fixed points of P^2k (a pitchfork): it is followed from the point along the -1
  eigenvector until its two halves swap or meet, where it returns to period k at another
  doubling, located on the period-k branch;
- Neimark-Sacker: prod_{i<j} (mu_i mu_j - 1) (a complex pair on the unit circle; a real pair with
  mu_i mu_j = 1 is a neutral saddle, not a bifurcation);
- grazing: the number of impacts changes; located on the signed gap of the peak nearest to the
  obstacle;
- a non-smooth fold (the branch turns back at a grazing): a fold and a grazing at its tip, which
  is bracketed by the existence of the orbits of the two sides (``events._tip``).

Each point's bracket is the width of a parameter interval shown to hold it (``Bifurcation``).

Modules: the problem, its options and its results (``problem``), following one branch
(``follow``), its bifurcations (``events``), switching onto period-2k branches and the whole
continuation (``switching``), and the result files (``io``).
"""
