"""The paper's labels and their printed numbers (Singh & Jain, IEEEtran LaTeX source).

Docstrings cite equations by their LaTeX label (``eq. control_law_transformed``), which is
stable; the printed number is what a reader of the PDF sees. The numbers were counted from
the LaTeX source (equation, align and subequations environments, ``\\nonumber`` lines
skipped; theorem-like environments each with their own counter, as its ``\\newtheorem``
lines declare). The README's equation table is generated from :data:`PAPER_LABELS`.
"""

from __future__ import annotations

PAPER_LABELS: dict[str, tuple[str, str]] = {
    "thm_main_theorem": ("Theorem 1", "mapping of nonconcentric circles to concentric ones"),
    "mobius_transformation": ("(4)", "the Möbius map f(r) = (r + alpha) / (1 + alpha r) in standard form"),
    "mobius_roots": ("(5)", "the quadratic whose roots are alpha_s and alpha_l"),
    "circle_images": ("(6)", "radii of the images of the orbit and the fence"),
    "mobius_rrot_normalized": ("(7)", "the normalised root equation alpha^2 + b alpha + 1 = 0"),
    "alpha_s": ("(10)", "the small root"),
    "alpha_l": ("(11)", "the large root"),
    "thm_mapping of regions between circles": ("Theorem 2", "which region maps to which (Cases I, II)"),
    "example_1": ("Example 1", "C' encircles C: the Section 7 and Khepera geometry"),
    "remark_coordinate_transformation": ("Remark 1", "from world coordinates to the standard form"),
    "dyn": ("(15)", "the unicycle model"),
    "error": ("(16)", "the orbit error e in the actual plane"),
    "problem": ("Problem 1", "the problem in the actual plane"),
    "position_trnsformed_plane": ("(17)", "rho = f(r)"),
    "tdyn": ("(18)", "the transformed unicycle"),
    "thm_sense_of_rotation": ("Theorem 3", "sense of rotation in the two planes"),
    "error_transformed_plane": ("(19)", "the error E in the transformed plane"),
    "sigma": ("(20)", "sigma, by root and direction"),
    "delta_transformed": ("(21)", "delta_T, the barrier radius"),
    "Lyapunov_function": ("(22)", "the barrier Lyapunov function"),
    "error_transformed_plane_dot": ("(24)", "dE/dt"),
    "control_law_transformed": ("(26)", "the control law Omega in the transformed plane"),
    "rho_dot": ("(42)", "d rho / dt"),
    "chi_dot_final": ("(46)", "d chi / dt"),
    "transformed_speed_in_actual_plane_parameters": ("(52)", "|d rho/dt| in actual-plane terms"),
    "e_gamma_final": ("(53)", "e^{i gamma} in actual-plane terms"),
    "inverse_position_in_actual_plane": ("(54)", "the inverse map r = f^{-1}(rho)"),
    "initial_condition_inequality": ("(65)", "|E(0)| < delta_T in actual-plane terms"),
    "initial_conditions": ("(66)", "the feasible initial conditions"),
    "convex_combination_radii_positive": ("(68)", "the convex-combination radius nu_Theta"),
    "thm6": ("Theorem 8", "a-priori bounds on |E|, rho, the position and |omega|"),
    "strict_bound_error": ("(70)", "the bound on |E|"),
    "strict_bound_rho": ("(71)", "the bound on |rho|"),
    "stric_bound_Omega_1": ("(72)", "the bound on |Omega|"),
    "r_bound_new": ("(74)", "the position bound"),
    "strict_bound_omega_1": ("(75)", "the bound on |omega|"),
    "plot1": ("Fig. (Section 7)", "simulation: trajectories, errors and commands"),
    "plot2": ("Fig. (Section 7)", "simulation with alpha_l"),
    "khepera": ("(81)", "(v, omega) to wheel speeds of the Khepera IV"),
}
"""LaTeX label -> (printed number, what it is), for the labels this package cites."""
