// sdflang primitives: sd_* (point first, then the shape's parameters). See prelude.cl for the
// conventions: y up, centred on the origin; sizes are full extents unless said otherwise.

// sphere of radius r; exact
FN VT sd_sphere(VT x, VT y, VT z, float r) { return vlen3(x, y, z) - r; }

// box of half extents (hx, hy, hz) with edges rounded by rnd; exact
FN VT sd_box(VT x, VT y, VT z, float hx, float hy, float hz, float rnd) {
    VT qx = fabs(x) - (hx - rnd), qy = fabs(y) - (hy - rnd), qz = fabs(z) - (hz - rnd);
    VT ox = vmax(qx, (VT)(0.0f)), oy = vmax(qy, (VT)(0.0f)), oz = vmax(qz, (VT)(0.0f));
    return vlen3(ox, oy, oz) + vmin(vmax(qx, vmax(qy, qz)), (VT)(0.0f)) - rnd;
}

// ring in the xz plane, ring radius major, tube radius minor; exact
FN VT sd_torus(VT x, VT y, VT z, float major, float minor) {
    return vlen2(vlen2(x, z) - major, y) - minor;
}

// capped cylinder on the y axis, radius r, half height hh; exact
FN VT sd_cylinder(VT x, VT y, VT z, float r, float hh) {
    VT dx = vlen2(x, z) - r, dy = fabs(y) - hh;
    return vmin(vmax(dx, dy), (VT)(0.0f)) + vlen2(vmax(dx, (VT)(0.0f)), vmax(dy, (VT)(0.0f)));
}

// segment a..b thickened by r; inv = 1/dot(b-a, b-a), 0 when a == b; exact
FN VT sd_capsule(VT x, VT y, VT z, float ax, float ay, float az, float bax, float bay,
                 float baz, float inv, float r) {
    VT px = x - ax, py = y - ay, pz = z - az;
    VT h = vclamp((px * bax + py * bay + pz * baz) * inv, 0.0f, 1.0f);
    return vlen3(px - bax * h, py - bay * h, pz - baz * h) - r;
}

// frustum on the y axis, radius r1 at y = -hh and r2 at y = +hh (Quilez's capped cone); exact
FN VT sd_cone(VT x, VT y, VT z, float r1, float r2, float hh) {
    VT qx = vlen2(x, z), qy = y;
    float k2x = r2 - r1, k2y = 2.0f * hh;
    float inv = 1.0f / (k2x * k2x + k2y * k2y);
    VT cax = qx - vmin(qx, VSEL((VT)(r2), (VT)(r1), qy < 0.0f));
    VT cay = fabs(qy) - hh;
    VT t = vclamp(((r2 - qx) * k2x + (hh - qy) * k2y) * inv, 0.0f, 1.0f);
    VT cbx = qx - r2 + k2x * t, cby = qy - hh + k2y * t;
    VT s = VSEL((VT)(1.0f), (VT)(-1.0f), (cbx < 0.0f) & (cay < 0.0f));
    return s * sqrt(vmin(cax * cax + cay * cay, cbx * cbx + cby * cby));
}

// half-space below the plane dot(p, n) = offset, n a unit vector; exact
FN VT sd_plane(VT x, VT y, VT z, float nx, float ny, float nz, float offset) {
    return x * nx + y * ny + z * nz - offset;
}

// axis-aligned ellipsoid with semi-axes (rx, ry, rz); -min(r) at the centre; bound
FN VT sd_ellipsoid(VT x, VT y, VT z, float rx, float ry, float rz) {
    VT k0 = vlen3(x / rx, y / ry, z / rz);
    VT k1 = vlen3(x / (rx * rx), y / (ry * ry), z / (rz * rz));
    float rmin = fmin(rx, fmin(ry, rz));
    return VSEL(k0 * (k0 - 1.0f) / k1, (VT)(-rmin), k1 == 0.0f);
}

// regular octahedron, centre-to-vertex s (Quilez's exact sdOctahedron); exact
FN VT sd_octahedron(VT x, VT y, VT z, float s) {
    x = fabs(x); y = fabs(y); z = fabs(z);
    VT m = x + y + z - s;
    VI cx = 3.0f * x < m, cy = 3.0f * y < m, cz = 3.0f * z < m;
    VT qx = VSEL(VSEL(z, y, cy), x, cx);
    VT qy = VSEL(VSEL(x, z, cy), y, cx);
    VT qz = VSEL(VSEL(y, x, cy), z, cx);
    VT k = vclamp(0.5f * (qz - qy + s), 0.0f, s);
    VT inner = vlen3(qx, qy - s + k, qz - k);
    return VSEL(m * 0.57735027f, inner, cx | cy | cz);
}

// ---------------------------------------------------------------- 2D, in the xy plane

// disc of radius r; exact
FN VT sd_circle(VT x, VT y, float r) { return vlen2(x, y) - r; }

// rectangle of half extents (hx, hy), corners rounded by rnd; exact
FN VT sd_rect(VT x, VT y, float hx, float hy, float rnd) {
    VT qx = fabs(x) - (hx - rnd), qy = fabs(y) - (hy - rnd);
    return vlen2(vmax(qx, (VT)(0.0f)), vmax(qy, (VT)(0.0f))) + vmin(vmax(qx, qy), (VT)(0.0f)) - rnd;
}

// segment a..b, unsigned; inv = 1/dot(b-a, b-a), 0 when a == b; exact
FN VT sd_segment(VT x, VT y, float ax, float ay, float bax, float bay, float inv) {
    VT px = x - ax, py = y - ay;
    VT h = vclamp((px * bax + py * bay) * inv, 0.0f, 1.0f);
    return vlen2(px - bax * h, py - bay * h);
}

// polygon of n vertices v (even-odd inside test; Quilez's sdPolygon), scaled by s; exact.
// Written once for both address spaces: sd_polygon reads the generated code's constant
// arrays, sd_polygon_g the tape's global buffer (x0 y0 x1 y1 ...).
#define SD_POLYGON(NAME, SPACE, VX, VY)                                                      \
    FN VT NAME(VT x, VT y, SPACE const float *v, int n, float s) {                           \
        x = x / s; y = y / s;                                                                \
        VT d = (x - VX(0)) * (x - VX(0)) + (y - VY(0)) * (y - VY(0));                        \
        VT sign = (VT)(1.0f);                                                                \
        for (int i = 0, j = n - 1; i < n; j = i, i++) {                                      \
            float ex = VX(j) - VX(i), ey = VY(j) - VY(i);                                    \
            float ee = ex * ex + ey * ey;                                                    \
            float inv = ee > 0.0f ? 1.0f / ee : 0.0f;                                        \
            VT wx = x - VX(i), wy = y - VY(i);                                               \
            VT h = vclamp((wx * ex + wy * ey) * inv, 0.0f, 1.0f);                            \
            VT bx = wx - ex * h, by = wy - ey * h;                                           \
            d = vmin(d, bx * bx + by * by);                                                  \
            VI c1 = VM(y >= VY(i)), c2 = VM(y < VY(j)), c3 = VM(ex * wy > ey * wx);          \
            VI flip = (c1 & c2 & c3) | (~c1 & ~c2 & ~c3);                                    \
            sign = VSEL(sign, -sign, flip);                                                  \
        }                                                                                    \
        return sign * sqrt(d) * s;                                                           \
    }
#define POLY_X(i) v[2 * (i)]
#define POLY_Y(i) v[2 * (i) + 1]
SD_POLYGON(sd_polygon, constant, POLY_X, POLY_Y)
SD_POLYGON(sd_polygon_g, global, POLY_X, POLY_Y)
