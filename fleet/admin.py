from django.contrib import admin

from fleet.models import Farm, Field, Membership, Place


class MembershipInline(admin.TabularInline):
    model = Membership
    extra = 0
    autocomplete_fields = ["user"]


@admin.register(Farm)
class FarmAdmin(admin.ModelAdmin):
    list_display = ["name", "slug", "lat", "lon", "utm_epsg"]
    search_fields = ["name", "slug"]
    prepopulated_fields = {"slug": ["name"]}
    inlines = [MembershipInline]


@admin.register(Membership)
class MembershipAdmin(admin.ModelAdmin):
    list_display = ["user", "farm", "role"]
    list_filter = ["role", "farm"]
    search_fields = ["user__username", "farm__name"]


@admin.register(Field)
class FieldAdmin(admin.ModelAdmin):
    list_display = ["name", "farm", "area_ha", "headland_m"]
    list_filter = ["farm"]
    search_fields = ["name"]
    readonly_fields = ["area_ha"]


@admin.register(Place)
class PlaceAdmin(admin.ModelAdmin):
    list_display = ["name", "kind", "farm", "lat", "lon", "radius_m"]
    list_filter = ["kind", "farm"]
    search_fields = ["name"]
