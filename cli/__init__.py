"""pmcam's command-line front end (installed as ``pmcam_cli``; console script ``pmcam``)."""
