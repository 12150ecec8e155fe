-- Derive the ideals of G (Example 2.3) and check G' (Example 2.4) of
-- Kileel-Kukelova-Pajdla-Sturmfels, "Distortion varieties", FoCM 2018.
-- Run:  M2 --script scripts/derive_G.m2
-- Prints machine-readable lines "KEY: value" that scripts/derive_G.py parses.
R = QQ[f, x11,x12,x13,x21,x22,x23,x31,x32,x33, MonomialOrder => Eliminate 1];
X = matrix{{x11,x12,x13},{x21,x22,x23},{x31,x32,x33}};
k = matrix{{f,0,0},{0,f,0},{0,0,1_R}};
essential = y -> ideal(det y) + ideal(2*y*(transpose y)*y - trace(y*(transpose y))*y);
-- G = closure of {x : k x k in E for some f}; f = 0 is not allowed (k invertible).
J = saturate(essential(k*X*k), f);
G = eliminate(f, J);
S = QQ[x11,x12,x13,x21,x22,x23,x31,x32,x33];
phi = map(S, R, {0_S} | gens S);
GS = trim phi G;
print("G_NUMGENS: " | toString numgens GS);
print("G_DEGREES: " | toString flatten degrees GS);
print("G_DIM: " | toString (dim GS - 1));
print("G_DEGREE: " | toString degree GS);
print("G_CODIM: " | toString codim GS);
for g in flatten entries gens GS do print("G_GEN: " | toString g);
XS = matrix{{x11,x12,x13},{x21,x22,x23},{x31,x32,x33}};
print("G_PRIME: " | toString isPrime GS);
-- G': the four maximal minors of the 3x4 matrix (13).
M = matrix{{x11,x12,x13, x21*x31+x22*x32+x23*x33},
           {x21,x22,x23, -x11*x31-x12*x32-x13*x33},
           {x31,x32,x33, 0}};
Gp = minors(3, M);
print("GP_NUMGENS: " | toString numgens trim Gp);
print("GP_DEGREES: " | toString flatten degrees trim Gp);
print("GP_DIM: " | toString (dim Gp - 1));
print("GP_DEGREE: " | toString degree Gp);
print("GP_PRIME: " | toString isPrime Gp);
print("GP_RADICAL_EQUAL: " | toString (radical Gp == Gp));
-- which side carries the calibration: compare with elimination from k x, x k (k = diag(f,f,1)).
R2 = QQ[f, x11,x12,x13,x21,x22,x23,x31,x32,x33, MonomialOrder => Eliminate 1];
X2 = matrix{{x11,x12,x13},{x21,x22,x23},{x31,x32,x33}};
k2 = matrix{{f,0,0},{0,f,0},{0,0,1_R2}};
phi2 = map(S, R2, {0_S} | gens S);
GleftK = trim phi2 eliminate(f, saturate(essential(k2*X2), f));
GrightK = trim phi2 eliminate(f, saturate(essential(X2*k2), f));
print("GP_EQUALS_KX: " | toString (GleftK == Gp));
print("GP_EQUALS_XK: " | toString (GrightK == Gp));
use S;
-- Symmetry groups used by scripts/compute_fans.py: which of the 144 maps
-- x -> P x Q (and x -> (P x Q)^T), P, Q permutation matrices, preserve each ideal.
XS = matrix{{x11,x12,x13},{x21,x22,x23},{x31,x32,x33}};
GppS = sub(Gp, matrix{{x11,x21,x31,x12,x22,x32,x13,x23,x33}});
P3 = permutations 3;
for mm in {("E", essential XS), ("G", GS), ("Gp", Gp), ("Gpp", GppS)} do (
  I := mm#1; cnt := 0; tOK := false; rowsOK := {}; colsOK := {};
  for r in P3 do for c in P3 do for t in {false, true} do (
     Y := matrix table(3, 3, (i,j) -> XS_(r#i, c#j));
     if t then Y = transpose Y;
     if (map(S, S, flatten entries Y))(I) == I then (
        cnt = cnt + 1;
        if c == {0,1,2} and not t then rowsOK = append(rowsOK, r);
        if r == {0,1,2} and not t then colsOK = append(colsOK, c);
        if r == {0,1,2} and c == {0,1,2} and t then tOK = true));
  print("SYM_" | mm#0 | ": order " | toString cnt | "; row perms " | toString rowsOK
        | "; column perms " | toString colsOK | "; transpose " | toString tOK));
