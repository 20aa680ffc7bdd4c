"""Independent certificate verifier: exact polygon C-space reachability, no MIP variables.

    from certgrasp_ros.verifier import verify_plan, verify_plan_file
    cert = verify_plan(pieces, finger_radius, waypoints, dtheta_deg=0.5)
    cert.certified, cert.to_dict(), cert.sample_q0(100, rng)

Only pieces, the finger radius and the finger waypoints are read; verify_plan_dict and
verify_plan_file also check a plan's joint trajectory against them (trajectory.py). See
certificate.py for the checks and cspace_cells.py / reach.py for why the verdict is
conservative.
"""

from certgrasp_ros.verifier.certificate import (
    DEFAULTS,
    Certificate,
    VerifierOptions,
    verify_plan,
    verify_plan_dict,
    verify_plan_file,
)

__all__ = [
    "DEFAULTS",
    "Certificate",
    "VerifierOptions",
    "verify_plan",
    "verify_plan_dict",
    "verify_plan_file",
]
