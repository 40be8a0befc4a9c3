"""Figures drawn with matplotlib: each function draws into a given ``ax`` (or a new Figure) and
returns the Figure; ``results`` holds the plots of result objects, the others one study each."""
